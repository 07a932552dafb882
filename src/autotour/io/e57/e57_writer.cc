#include "autotour/io/e57/e57_writer.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include "autotour/core/error.h"
#include "autotour/io/e57/e57_pages.h"

namespace autotour::io::e57 {
namespace {

void Put(std::vector<std::uint8_t>* out, const void* p, std::size_t n) {
  const auto* b = static_cast<const std::uint8_t*>(p);
  out->insert(out->end(), b, b + n);
}
template <typename T>
void PutLE(std::vector<std::uint8_t>* out, T v) {  // the host is little-endian (x86-64)
  Put(out, &v, sizeof(T));
}

std::uint64_t PhysicalFromLogical(std::uint64_t logical) {
  return logical / kPagePayload * kPageSize + logical % kPagePayload;
}

// A bytestream under construction: values appended least significant bit first.
struct BitWriter {
  std::vector<std::uint8_t> bytes;
  int used = 0;  // bits used in the last byte (0: it is full or there is none)
  void Append(std::uint64_t v, int bits) {
    for (int i = 0; i < bits; ++i) {
      if (used == 0) bytes.push_back(0);
      bytes.back() |= static_cast<std::uint8_t>(((v >> i) & 1) << used);
      used = (used + 1) % 8;
    }
  }
};

// A ScaledInteger coordinate: the stored integers' extremes and the bits per value.
struct Scaled {
  std::int64_t minimum = 0, maximum = 0;
  int bits = 0;
};
Scaled ScaledOf(const std::vector<double>& v, double scale) {
  Scaled s;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::int64_t q = std::llround(v[i] / scale);
    s.minimum = i == 0 ? q : std::min(s.minimum, q);
    s.maximum = i == 0 ? q : std::max(s.maximum, q);
  }
  const std::uint64_t range = static_cast<std::uint64_t>(s.maximum - s.minimum);
  s.bits = range == 0 ? 0 : 64 - std::countl_zero(range);
  return s;
}

int CoordinateBits(const WriterScan& s, int c) {
  if (s.scale > 0) return ScaledOf(s.coordinates[c], s.scale).bits;
  return s.single ? 32 : 64;
}

// The binary section of one scan at logical offset `start` of `out`.
void WriteSection(const WriterScan& s, std::vector<std::uint8_t>* out) {
  const std::size_t n = s.coordinates[0].size();
  std::vector<std::vector<std::uint8_t>> streams;
  for (const std::vector<double>& c : s.coordinates) {
    std::vector<std::uint8_t> bytes;
    if (s.scale > 0) {
      const Scaled q = ScaledOf(c, s.scale);
      BitWriter w;
      for (double v : c) {
        w.Append(static_cast<std::uint64_t>(std::llround(v / s.scale) - q.minimum), q.bits);
      }
      bytes = std::move(w.bytes);
    } else {
      for (double v : c) {
        if (s.single) {
          PutLE(&bytes, static_cast<float>(v));
        } else {
          PutLE(&bytes, v);
        }
      }
    }
    streams.push_back(std::move(bytes));
  }
  for (int c = 0; c < 3 && !s.rgb.empty(); ++c) {
    std::vector<std::uint8_t> bytes;
    for (const auto& rgb : s.rgb) bytes.push_back(rgb[c]);
    streams.push_back(std::move(bytes));
  }
  std::vector<int> record_bits = {CoordinateBits(s, 0), CoordinateBits(s, 1), CoordinateBits(s, 2)};
  if (!s.rgb.empty()) record_bits.insert(record_bits.end(), {8, 8, 8});
  if (!s.invalid_state.empty()) {
    BitWriter w;
    for (std::uint8_t v : s.invalid_state) w.Append(v, 2);
    streams.push_back(std::move(w.bytes));
    record_bits.push_back(2);
  }
  if (!s.intensity.empty()) {
    BitWriter w;
    for (std::uint16_t v : s.intensity) w.Append(std::min<std::uint16_t>(v, 4095), 12);
    streams.push_back(std::move(w.bytes));
    record_bits.push_back(12);
  }

  const std::size_t start = out->size();
  out->resize(start + 32, 0);
  // An empty packet first (type 2, a reader skips it), then the data packets.
  const std::size_t data_start = out->size();
  PutLE<std::uint8_t>(out, 2);
  PutLE<std::uint8_t>(out, 0);
  PutLE<std::uint16_t>(out, 7);
  PutLE<std::uint32_t>(out, 0);
  std::vector<std::size_t> pos(streams.size(), 0);
  for (std::size_t first = 0; first < n; first += s.records_per_packet) {
    const std::size_t k = std::min(s.records_per_packet, n - first);
    std::vector<std::uint16_t> lengths;
    for (std::size_t f = 0; f < streams.size(); ++f) {
      // The bytes that complete records first..first+k, so that a partly filled byte of a 2-bit
      // stream goes with the next packet: records straddle packets.
      const std::size_t end = std::min(streams[f].size(), (first + k) * record_bits[f] / 8);
      lengths.push_back(static_cast<std::uint16_t>(end - pos[f]));
    }
    if (first + k == n) {
      for (std::size_t f = 0; f < streams.size(); ++f) {
        lengths[f] = static_cast<std::uint16_t>(streams[f].size() - pos[f]);
      }
    }
    std::size_t length = 6 + 2 * streams.size();
    for (std::uint16_t l : lengths) length += l;
    const std::size_t padded = (length + 3) / 4 * 4;
    if (padded > 65536) throw InputError("WriteE57: records_per_packet too large", s.name);
    PutLE<std::uint8_t>(out, 1);
    PutLE<std::uint8_t>(out, 0);
    PutLE<std::uint16_t>(out, static_cast<std::uint16_t>(padded - 1));
    PutLE<std::uint16_t>(out, static_cast<std::uint16_t>(streams.size()));
    for (std::uint16_t l : lengths) PutLE(out, l);
    for (std::size_t f = 0; f < streams.size(); ++f) {
      Put(out, streams[f].data() + pos[f], lengths[f]);
      pos[f] += lengths[f];
    }
    out->resize(out->size() + padded - length, 0);
  }
  // An index packet (type 0) at the end, as libE57Format writes; its entries are not needed
  // for sequential reading, so it holds none.
  const std::size_t index_start = out->size();
  PutLE<std::uint8_t>(out, 0);
  PutLE<std::uint8_t>(out, 0);
  PutLE<std::uint16_t>(out, 15);
  PutLE<std::uint16_t>(out, 0);  // entry count
  PutLE<std::uint8_t>(out, 0);   // index level
  out->resize(out->size() + 9, 0);
  std::uint8_t* h = out->data() + start;
  h[0] = 1;
  const std::uint64_t length = out->size() - start;
  const std::uint64_t data = PhysicalFromLogical(data_start);
  const std::uint64_t index = PhysicalFromLogical(index_start);
  std::memcpy(h + 8, &length, 8);
  std::memcpy(h + 16, &data, 8);
  std::memcpy(h + 24, &index, 8);
}

std::string FloatField(const char* name, const WriterScan& s, const std::vector<double>& v) {
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  return fmt::format(
      "<{0} type=\"Float\" precision=\"{1}\" minimum=\"{2:.17g}\" "
      "maximum=\"{3:.17g}\"/>\n",
      name, s.single ? "single" : "double", v.empty() ? 0.0 : *lo, v.empty() ? 0.0 : *hi);
}

}  // namespace

std::string WriteE57(const std::vector<WriterScan>& scans) {
  std::vector<std::uint8_t> logical(kFileHeaderSize, 0);
  std::vector<std::uint64_t> offsets;
  for (const WriterScan& s : scans) {
    offsets.push_back(PhysicalFromLogical(logical.size()));
    WriteSection(s, &logical);
  }
  std::string xml =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<e57Root type=\"Structure\" xmlns=\"http://www.astm.org/COMMIT/E57/2010-e57-v1.0\">\n"
      "<formatName type=\"String\"><![CDATA[ASTM E57 3D Imaging Data File]]></formatName>\n"
      "<versionMajor type=\"Integer\">1</versionMajor>\n"
      "<versionMinor type=\"Integer\">0</versionMinor>\n"
      "<data3D type=\"Vector\" allowHeterogeneousChildren=\"1\">\n";
  for (std::size_t i = 0; i < scans.size(); ++i) {
    const WriterScan& s = scans[i];
    const Pose& p = s.pose;
    xml += fmt::format(
        "<vectorChild type=\"Structure\">\n"
        "<guid type=\"String\"><![CDATA[{{writer-scan-{}}}]]></guid>\n"
        "<name type=\"String\"><![CDATA[{}]]></name>\n"
        "<pose type=\"Structure\"><rotation type=\"Structure\">"
        "<w type=\"Float\">{:.17g}</w><x type=\"Float\">{:.17g}</x><y type=\"Float\">{:.17g}</y>"
        "<z type=\"Float\">{:.17g}</z></rotation><translation type=\"Structure\">"
        "<x type=\"Float\">{:.17g}</x><y type=\"Float\">{:.17g}</y><z type=\"Float\">{:.17g}</z>"
        "</translation></pose>\n"
        "<points type=\"CompressedVector\" fileOffset=\"{}\" recordCount=\"{}\">\n"
        "<prototype type=\"Structure\">\n",
        i, s.name, p.rotation_wxyz[0], p.rotation_wxyz[1], p.rotation_wxyz[2], p.rotation_wxyz[3],
        p.translation[0], p.translation[1], p.translation[2], offsets[i], s.coordinates[0].size());
    const char* names[2][3] = {{"cartesianX", "cartesianY", "cartesianZ"},
                               {"sphericalRange", "sphericalAzimuth", "sphericalElevation"}};
    for (int c = 0; c < 3; ++c) {
      if (s.scale > 0) {
        const Scaled q = ScaledOf(s.coordinates[c], s.scale);
        xml += fmt::format(
            "<{} type=\"ScaledInteger\" minimum=\"{}\" maximum=\"{}\" scale=\"{:.17g}\" "
            "offset=\"0\"/>\n",
            names[s.spherical][c], q.minimum, q.maximum, s.scale);
      } else {
        xml += FloatField(names[s.spherical][c], s, s.coordinates[c]);
      }
    }
    if (!s.rgb.empty()) {
      for (const char* c : {"colorRed", "colorGreen", "colorBlue"}) {
        xml += fmt::format("<{} type=\"Integer\" minimum=\"0\" maximum=\"255\"/>\n", c);
      }
    }
    if (!s.invalid_state.empty()) {
      xml += fmt::format("<{}InvalidState type=\"Integer\" minimum=\"0\" maximum=\"2\"/>\n",
                         s.spherical ? "spherical" : "cartesian");
    }
    if (!s.intensity.empty()) {
      xml += "<intensity type=\"Integer\" minimum=\"0\" maximum=\"4095\"/>\n";
    }
    xml +=
        "</prototype>\n<codecs type=\"Vector\" allowHeterogeneousChildren=\"1\"></codecs>\n"
        "</points>\n</vectorChild>\n";
  }
  xml += "</data3D>\n</e57Root>\n";
  const std::uint64_t xml_physical = PhysicalFromLogical(logical.size());
  Put(&logical, xml.data(), xml.size());

  const std::uint64_t pages = (logical.size() + kPagePayload - 1) / kPagePayload;
  logical.resize(pages * kPagePayload, 0);
  std::uint8_t* h = logical.data();
  std::memcpy(h, "ASTM-E57", 8);
  const std::uint32_t major = 1, minor = 0;
  const std::uint64_t file_length = pages * kPageSize, xml_length = xml.size(),
                      page_size = kPageSize;
  std::memcpy(h + 8, &major, 4);
  std::memcpy(h + 12, &minor, 4);
  std::memcpy(h + 16, &file_length, 8);
  std::memcpy(h + 24, &xml_physical, 8);
  std::memcpy(h + 32, &xml_length, 8);
  std::memcpy(h + 40, &page_size, 8);
  std::string file(file_length, '\0');
  for (std::uint64_t i = 0; i < pages; ++i) {
    std::uint8_t* page = reinterpret_cast<std::uint8_t*>(file.data()) + i * kPageSize;
    std::memcpy(page, logical.data() + i * kPagePayload, kPagePayload);
    const std::uint32_t crc = Crc32c(page, kPagePayload);
    for (int k = 0; k < 4; ++k)
      page[kPagePayload + k] = static_cast<std::uint8_t>(crc >> (24 - 8 * k));
  }
  return file;
}

}  // namespace autotour::io::e57
