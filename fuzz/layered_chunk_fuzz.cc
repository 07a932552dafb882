// libFuzzer target: the LAZ 1.4 layered chunk decoder (src/autotour/io/laz/layered_chunk.h) on
// arbitrary chunks. The only acceptable outcomes are a decode or an InputError; a crash, a
// sanitizer report, another exception or a hang is a finding.
//
// Input: byte 0 picks the item list (PDRF 6-10 with or without extra bytes, item version 3 or 4),
// bytes 1-2 the point count minus one (14 bits: up to 16,384 points), byte 3 the framing:
//  * even: the rest is the chunk as it is (exercises the framing checks);
//  * odd: the rest is the raw first record, then the layer payload; the target writes the count
//    and a layer table that adds up itself, splitting the payload at fractions taken from its
//    first bytes, so that most inputs get past the framing and into the item decoders.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/io/laz/laszip_vlr.h"
#include "autotour/io/laz/layered_chunk.h"

namespace {

using autotour::io::laz::ItemType;
using autotour::io::laz::LaszipInfo;
using autotour::io::laz::LaszipItem;

LaszipInfo ItemsFor(std::uint8_t selector, std::size_t* layers) {
  const std::uint16_t v = (selector & 8) ? 4 : 3;
  LaszipInfo info;
  info.compressor = autotour::io::laz::Compressor::kLayeredChunked;
  const LaszipItem point{ItemType::kPoint14, 30, v};
  const LaszipItem rgb{ItemType::kRgb14, 6, v};
  const LaszipItem nir{ItemType::kRgbNir14, 8, v};
  const LaszipItem wave{ItemType::kWavePacket14, 29, v};
  switch (selector % 7) {
    case 0: info.items = {point}; break;
    case 1: info.items = {point, rgb}; break;
    case 2: info.items = {point, nir}; break;
    case 3: info.items = {point, {ItemType::kByte14, 3, v}}; break;
    case 4: info.items = {point, nir, {ItemType::kByte14, 2, v}}; break;
    case 5: info.items = {point, wave}; break;
    default: info.items = {point, nir, wave, {ItemType::kByte14, 1, v}}; break;
  }
  *layers = 0;
  for (const LaszipItem& item : info.items) {
    switch (item.type) {
      case ItemType::kPoint14: *layers += 9; break;
      case ItemType::kRgbNir14: *layers += 2; break;
      case ItemType::kByte14: *layers += item.size; break;
      default: *layers += 1; break;
    }
  }
  return info;
}

void PutU32(std::vector<std::uint8_t>* out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 4) return 0;
  std::size_t layers = 0;
  const LaszipInfo info = ItemsFor(data[0], &layers);
  std::size_t record_length = 0;
  for (const LaszipItem& item : info.items) record_length += item.size;
  const std::uint32_t count = 1u + (data[1] | (std::uint32_t{data[2] & 0x3Fu} << 8));
  const bool framed = (data[3] & 1) != 0;
  data += 4;
  size -= 4;

  std::vector<std::uint8_t> chunk;
  if (!framed || size < record_length + layers) {
    chunk.assign(data, data + size);
  } else {
    chunk.assign(data, data + record_length);
    const std::uint8_t* weights = data + record_length;
    const std::uint8_t* payload = weights + layers;
    const std::size_t payload_size = size - record_length - layers;
    PutU32(&chunk, count);
    std::uint64_t total_weight = 0;
    for (std::size_t i = 0; i < layers; ++i) total_weight += weights[i];
    std::size_t given = 0;
    for (std::size_t i = 0; i < layers; ++i) {
      std::size_t s = total_weight == 0 ? 0 : payload_size * weights[i] / total_weight;
      if (i + 1 == layers) s = payload_size - given;
      PutU32(&chunk, static_cast<std::uint32_t>(s));
      given += s;
    }
    chunk.insert(chunk.end(), payload, payload + payload_size);
  }
  std::vector<std::uint8_t> records(std::size_t{count} * record_length);
  try {
    autotour::io::laz::DecodeLayeredChunk(info, chunk, count, records.data(), "fuzz.laz");
  } catch (const autotour::InputError&) {
  }
  return 0;
}
