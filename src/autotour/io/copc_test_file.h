#pragma once

// Synthetic COPC files for the tests (io/copc_test.cc, pipeline/copc_octree_test.cc, fuzz seeds):
// the layout of COPC 1.0 (LAS 1.4 header, the info VLR first, the node chunks, the hierarchy
// EVLR), with each node's "chunk" holding its uncompressed point records, so that a copying test
// decoder (RawChunkDecoder) stands in for LAZ. The real files are in ../shared/data.

#include <array>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/io/copc.h"

namespace autotour::io::testing {

struct TestCopcNode {
  CopcKey key;
  std::vector<std::array<std::int32_t, 3>> xyz;   // integer coordinates (world = xyz * scale)
  std::vector<std::array<std::uint16_t, 3>> rgb;  // PDRF 7: one per point; PDRF 6: intensity[0]
  std::int32_t declared_count = -2;               // -2: xyz.size()
};

struct TestCopcOptions {
  int pdrf = 7;
  std::array<double, 3> center = {8, 8, 8};
  double halfsize = 8, spacing = 0.125;
  double scale = 0.001;
  std::int64_t declared_points = -1;  // -1: the sum of the nodes
};

template <typename T>
void PutLE(std::vector<std::uint8_t>* b, std::size_t at, T v) {
  if (b->size() < at + sizeof(T)) b->resize(at + sizeof(T), 0);
  std::memcpy(b->data() + at, &v, sizeof(T));
}

// The bytes of a COPC file holding `nodes` in one hierarchy page (entries in the given order).
// Offsets of the page and of its entries: page_offset_out (may be null).
inline std::vector<std::uint8_t> MakeTestCopc(const std::vector<TestCopcNode>& nodes,
                                              const TestCopcOptions& o = {},
                                              std::size_t* page_offset_out = nullptr) {
  const std::size_t record = o.pdrf == 6 ? 30 : 36;
  std::vector<std::uint8_t> b(kCopcInfoOffset + kCopcInfoSize, 0);
  std::memcpy(b.data(), "LASF", 4);
  b[24] = 1;
  b[25] = 4;
  PutLE<std::uint16_t>(&b, 94, 375);
  b[104] = static_cast<std::uint8_t>(o.pdrf | 0x80);
  PutLE<std::uint16_t>(&b, 105, static_cast<std::uint16_t>(record));
  for (int a = 0; a < 3; ++a) {
    PutLE<double>(&b, 131 + 8 * a, o.scale);
    PutLE<double>(&b, 155 + 8 * a, 0.0);
  }
  std::memcpy(b.data() + kCopcInfoVlrOffset + 2, "copc", 4);
  PutLE<std::uint16_t>(&b, kCopcInfoVlrOffset + 18, 1);
  PutLE<std::uint16_t>(&b, kCopcInfoVlrOffset + 20, static_cast<std::uint16_t>(kCopcInfoSize));
  for (int a = 0; a < 3; ++a) PutLE<double>(&b, kCopcInfoOffset + 8 * a, o.center[a]);
  PutLE<double>(&b, kCopcInfoOffset + 24, o.halfsize);
  PutLE<double>(&b, kCopcInfoOffset + 32, o.spacing);
  // The LASzip VLR: layered chunks, POINT14 (+ RGB14 for PDRF 7), version 3.
  {
    const std::size_t v = b.size();
    const std::uint16_t items = o.pdrf == 6 ? 1 : 2;
    b.resize(v + 54 + 34 + 6 * items, 0);
    std::memcpy(b.data() + v + 2, "laszip encoded", 14);
    PutLE<std::uint16_t>(&b, v + 18, 22204);
    PutLE<std::uint16_t>(&b, v + 20, static_cast<std::uint16_t>(34 + 6 * items));
    const std::size_t p = v + 54;
    PutLE<std::uint16_t>(&b, p, 3);  // compressor: layered chunked
    b[p + 4] = 3;                    // LASzip 3.4
    b[p + 5] = 4;
    PutLE<std::uint32_t>(&b, p + 12, 0xFFFFFFFFu);  // variable chunks
    PutLE<std::uint16_t>(&b, p + 32, items);
    PutLE<std::uint16_t>(&b, p + 34, 10);  // POINT14
    PutLE<std::uint16_t>(&b, p + 36, 30);
    PutLE<std::uint16_t>(&b, p + 38, 3);
    if (items == 2) {
      PutLE<std::uint16_t>(&b, p + 40, 11);  // RGB14
      PutLE<std::uint16_t>(&b, p + 42, 6);
      PutLE<std::uint16_t>(&b, p + 44, 3);
    }
    PutLE<std::uint32_t>(&b, 96, static_cast<std::uint32_t>(b.size()));
    PutLE<std::uint32_t>(&b, 100, 2);
  }
  std::vector<std::array<std::uint64_t, 2>> chunks;  // offset, size
  std::uint64_t total = 0;
  for (const TestCopcNode& n : nodes) {
    const std::size_t at = b.size();
    for (std::size_t i = 0; i < n.xyz.size(); ++i) {
      const std::size_t p = at + i * record;
      b.resize(p + record, 0);
      for (int a = 0; a < 3; ++a) PutLE<std::int32_t>(&b, p + 4 * a, n.xyz[i][a]);
      if (o.pdrf == 6) {
        PutLE<std::uint16_t>(&b, p + 12, i < n.rgb.size() ? n.rgb[i][0] : 0);
      } else if (i < n.rgb.size()) {
        for (int k = 0; k < 3; ++k) PutLE<std::uint16_t>(&b, p + 30 + 2 * k, n.rgb[i][k]);
      }
    }
    chunks.push_back({at, n.xyz.size() * record});
    total += n.xyz.size();
  }
  // The hierarchy EVLR: a 60-byte header, then one page.
  const std::size_t evlr = b.size();
  b.resize(evlr + 60, 0);
  std::memcpy(b.data() + evlr + 2, "copc", 4);
  PutLE<std::uint16_t>(&b, evlr + 18, 1000);
  PutLE<std::uint64_t>(&b, evlr + 20, nodes.size() * kCopcEntrySize);
  const std::size_t page = b.size();
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const std::size_t e = page + i * kCopcEntrySize;
    const TestCopcNode& n = nodes[i];
    PutLE<std::int32_t>(&b, e, n.key.level);
    PutLE<std::int32_t>(&b, e + 4, n.key.x);
    PutLE<std::int32_t>(&b, e + 8, n.key.y);
    PutLE<std::int32_t>(&b, e + 12, n.key.z);
    const std::int32_t count =
        n.declared_count == -2 ? static_cast<std::int32_t>(n.xyz.size()) : n.declared_count;
    PutLE<std::uint64_t>(&b, e + 16, count > 0 ? chunks[i][0] : 0);
    PutLE<std::int32_t>(&b, e + 24, count > 0 ? static_cast<std::int32_t>(chunks[i][1]) : 0);
    PutLE<std::int32_t>(&b, e + 28, count);
  }
  PutLE<std::uint64_t>(&b, 235, evlr);
  PutLE<std::uint32_t>(&b, 243, 1);
  PutLE<std::uint64_t>(
      &b, 247, o.declared_points >= 0 ? static_cast<std::uint64_t>(o.declared_points) : total);
  PutLE<std::uint64_t>(&b, kCopcInfoOffset + 40, page);
  PutLE<std::uint64_t>(&b, kCopcInfoOffset + 48, nodes.size() * kCopcEntrySize);
  if (page_offset_out != nullptr) *page_offset_out = page;
  return b;
}

// The test decoder: the "chunk" is the records themselves.
inline void RawChunkDecoder(std::span<const std::uint8_t> chunk, std::uint32_t count,
                            std::uint8_t* records, const std::string& where, std::size_t record) {
  if (chunk.size() != count * record) throw InputError("raw test chunk of the wrong size", where);
  std::memcpy(records, chunk.data(), chunk.size());
}

}  // namespace autotour::io::testing
