// E57 reader (ASTM E2807-11): see docs/formats.md, "E57". The layers are e57_pages (pages and
// checksums), e57_xml (the XML section), e57_compressed_vector (the bit-packed records); this
// file maps records to points (coordinates, invalid states, pose, colour, intensity) and fills
// the CloudBuilder.

#include "autotour/io/e57/e57_reader.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/core/memory.h"
#include "autotour/io/e57/e57_compressed_vector.h"
#include "autotour/io/readers.h"

namespace autotour::io::e57 {
namespace {

// Records decoded per batch: big enough that the per-batch work vanishes, small enough that
// the columns stay in the L2 cache.
constexpr std::size_t kBatchRecords = 1 << 14;

// The world_from_scan rotation of a unit quaternion (w, x, y, z), row-major (E2807 "Pose":
// world = R(q) * p + t, q normalised).
std::array<double, 9> RotationMatrix(const std::array<double, 4>& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

int ColorBitsOf(const Field& f) {
  if (f.type == FieldType::kFloat) return 32;
  return f.bits <= 8 ? 8 : 16;
}

}  // namespace

Reader::Reader(const InputBytes& file) : file_(file), pages_(file) {
  const FileHeader& h = pages_.header();
  const std::uint64_t at = pages_.LogicalFromPhysical(h.xml_physical_offset, "the XML section");
  std::string xml(static_cast<std::size_t>(h.xml_logical_length), '\0');
  pages_.Read(at, xml.size(), reinterpret_cast<std::uint8_t*>(xml.data()), "the XML section");
  document_ = ParseXml(xml, file.path());
}

std::string Reader::Label(std::size_t i) const {
  return fmt::format("scan {} ('{}')", i, document_.scans[i].name);
}

ScanPlan Reader::Plan(std::size_t i) const {
  const ScanDescription& s = document_.scans[i];
  ScanPlan p;
  const std::array<int, 3> cartesian = {s.FieldIndex("cartesianX"), s.FieldIndex("cartesianY"),
                                        s.FieldIndex("cartesianZ")};
  const std::array<int, 3> spherical = {s.FieldIndex("sphericalRange"),
                                        s.FieldIndex("sphericalAzimuth"),
                                        s.FieldIndex("sphericalElevation")};
  auto all = [](const std::array<int, 3>& a) { return a[0] >= 0 && a[1] >= 0 && a[2] >= 0; };
  if (all(cartesian)) {
    p.coordinates = cartesian;
    p.invalid_state = s.FieldIndex("cartesianInvalidState");
  } else if (all(spherical)) {
    p.spherical = true;
    p.coordinates = spherical;
    p.invalid_state = s.FieldIndex("sphericalInvalidState");
  } else {
    throw InputError("E57 " + Label(i) +
                         " has neither cartesianX/Y/Z nor sphericalRange/Azimuth/Elevation fields",
                     file_.path());
  }
  const std::array<int, 3> color = {s.FieldIndex("colorRed"), s.FieldIndex("colorGreen"),
                                    s.FieldIndex("colorBlue")};
  if (all(color)) {
    p.color = color;
    for (int c = 0; c < 3; ++c) {
      const Field& f = s.fields[color[c]];
      p.color_bits = std::max(p.color_bits, ColorBitsOf(f));
      // The scan's colorLimits first (E2807: they give the range the values span), else the
      // field's own bounds.
      std::optional<std::array<double, 2>> limits = s.color_limits[c];
      if (!limits) limits = f.Range();
      if (!limits || !((*limits)[1] > (*limits)[0])) {
        limits = std::array<double, 2>{0.0, 255.0};
        p.color_limits_guessed = true;
      }
      p.color_limits[c] = *limits;
    }
  }
  p.intensity = s.FieldIndex("intensity");
  return p;
}

std::uint64_t Reader::Decode(std::size_t i, const std::function<void(const Batch&)>& sink) const {
  const ScanDescription& s = document_.scans[i];
  if (s.record_count == 0) return 0;
  const ScanPlan plan = Plan(i);
  CompressedVectorReader records(pages_, s, Label(i));

  // Quaternions are meant to be unit ones; tiny rounding in the file is normalised away, a zero
  // or non-finite one is an error.
  std::array<double, 4> q = s.pose.rotation_wxyz;
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!std::isfinite(norm) || norm < 1e-6) {
    throw InputError(fmt::format("E57 {}: its pose rotation ({}, {}, {}, {}) is not a rotation "
                                 "quaternion",
                                 Label(i), q[0], q[1], q[2], q[3]),
                     file_.path());
  }
  if (std::abs(norm - 1.0) > 1e-12) {
    for (double& v : q) v /= norm;
  }
  const std::array<double, 9> R = RotationMatrix(q);
  const std::array<double, 3>& t = s.pose.translation;
  const bool identity = q[0] == 1.0 && t[0] == 0.0 && t[1] == 0.0 && t[2] == 0.0;

  const std::size_t fields = s.fields.size();
  std::vector<std::vector<double>> column(fields);
  std::vector<double*> out(fields, nullptr);
  auto want = [&](int f) {
    if (f < 0) return;
    column[f].resize(kBatchRecords);
    out[f] = column[f].data();
  };
  for (int f : plan.coordinates) want(f);
  want(plan.invalid_state);
  for (int f : plan.color) want(f);
  want(plan.intensity);

  std::vector<double> x(kBatchRecords), y(kBatchRecords), z(kBatchRecords);
  std::vector<std::uint8_t> r, g, b;
  std::vector<float> intensity;
  std::vector<std::uint64_t> record(kBatchRecords);
  if (plan.has_color()) {
    r.resize(kBatchRecords);
    g.resize(kBatchRecords);
    b.resize(kBatchRecords);
  }
  if (plan.intensity >= 0) intensity.resize(kBatchRecords);
  std::array<double, 3> color_lo{}, color_gain{};
  for (int c = 0; c < 3; ++c) {
    color_lo[c] = plan.color_limits[c][0];
    color_gain[c] = 255.0 / (plan.color_limits[c][1] - plan.color_limits[c][0]);
  }
  auto to8 = [&](int c, double v) {
    const double u = (v - color_lo[c]) * color_gain[c];
    if (!(u > 0.0)) return std::uint8_t{0};  // also NaN
    return u >= 255.0 ? std::uint8_t{255} : static_cast<std::uint8_t>(u + 0.5);
  };

  // The common layout (cartesian, no invalid state, identity pose) passes the decoded columns on
  // as they are; the others are compacted and transformed into x, y, z below.
  const bool pass_through = !plan.spherical && plan.invalid_state < 0 && identity;
  std::uint64_t first = 0, dropped = 0;
  for (;;) {
    const std::size_t n = records.Next(kBatchRecords, out);
    if (n == 0) break;
    const double* c0 = out[plan.coordinates[0]];
    const double* c1 = out[plan.coordinates[1]];
    const double* c2 = out[plan.coordinates[2]];
    const double* state = plan.invalid_state >= 0 ? out[plan.invalid_state] : nullptr;
    Batch batch;
    if (pass_through) {
      for (std::size_t j = 0; j < n; ++j) record[j] = first + j;
      if (plan.has_color()) {
        for (int c = 0; c < 3; ++c) {
          const double* v = out[plan.color[c]];
          std::uint8_t* dst = c == 0 ? r.data() : c == 1 ? g.data() : b.data();
          for (std::size_t j = 0; j < n; ++j) dst[j] = to8(c, v[j]);
        }
      }
      if (plan.intensity >= 0) {
        const double* v = out[plan.intensity];
        for (std::size_t j = 0; j < n; ++j) intensity[j] = static_cast<float>(v[j]);
      }
      first += n;
      batch.size = n;
      batch.x = c0;
      batch.y = c1;
      batch.z = c2;
      if (plan.has_color()) {
        batch.r = r.data();
        batch.g = g.data();
        batch.b = b.data();
      }
      if (plan.intensity >= 0) batch.intensity = intensity.data();
      batch.record = record.data();
      sink(batch);
      continue;
    }
    std::size_t k = 0;
    for (std::size_t j = 0; j < n; ++j) {
      // Invalid states (E2807 tables for cartesianInvalidState / sphericalInvalidState): 0 valid,
      // 1 a direction only (cartesian) or no range (spherical), 2 nothing: only 0 is a point.
      if (state != nullptr && state[j] != 0.0) {
        ++dropped;
        continue;
      }
      double px = c0[j], py = c1[j], pz = c2[j];
      if (plan.spherical) {
        // E2807 "Spherical coordinates": x = r cos(el) cos(az), y = r cos(el) sin(az),
        // z = r sin(el), azimuth from +x towards +y, elevation from the xy plane.
        const double range = px, az = py, el = pz;
        const double ce = std::cos(el);
        px = range * ce * std::cos(az);
        py = range * ce * std::sin(az);
        pz = range * std::sin(el);
      }
      if (!identity) {
        const double wx = R[0] * px + R[1] * py + R[2] * pz + t[0];
        const double wy = R[3] * px + R[4] * py + R[5] * pz + t[1];
        const double wz = R[6] * px + R[7] * py + R[8] * pz + t[2];
        px = wx;
        py = wy;
        pz = wz;
      }
      x[k] = px;
      y[k] = py;
      z[k] = pz;
      record[k] = first + j;
      if (plan.has_color()) {
        r[k] = to8(0, out[plan.color[0]][j]);
        g[k] = to8(1, out[plan.color[1]][j]);
        b[k] = to8(2, out[plan.color[2]][j]);
      }
      if (plan.intensity >= 0) intensity[k] = static_cast<float>(out[plan.intensity][j]);
      ++k;
    }
    first += n;
    batch.size = k;
    batch.x = x.data();
    batch.y = y.data();
    batch.z = z.data();
    if (plan.has_color()) {
      batch.r = r.data();
      batch.g = g.data();
      batch.b = b.data();
    }
    if (plan.intensity >= 0) batch.intensity = intensity.data();
    batch.record = record.data();
    if (k > 0) sink(batch);
  }
  return dropped;
}

}  // namespace autotour::io::e57

namespace autotour::io {

void ReadE57(const InputBytes& file, CloudBuilder* builder, IntensityVector* intensity) {
  using e57::ScanPlan;
  const e57::Reader reader(file);
  const e57::Document& doc = reader.document();
  ScanInfo& info = builder->scan().info;
  const e57::FileHeader& h = reader.pages().header();
  const std::size_t count = doc.scans.size();
  info.format = fmt::format("e57 {}.{} ({} scan{})", h.version_major, h.version_minor, count,
                            count == 1 ? "" : "s");
  if (count == 0) {
    throw InputError(fmt::format("E57 file has no 3D scans (data3D is empty{})",
                                 doc.images > 0 ? fmt::format("; it holds {} image{}", doc.images,
                                                              doc.images == 1 ? "" : "s")
                                                : std::string()),
                     file.path());
  }
  const int selected = builder->options().e57_scan;
  if (selected >= static_cast<int>(count)) {
    throw InputError(fmt::format("--scan {}: the E57 file has {} scan{} (0 to {})", selected, count,
                                 count == 1 ? "" : "s", count - 1),
                     file.path());
  }
  std::vector<std::size_t> chosen;
  for (std::size_t i = 0; i < count; ++i) {
    if (selected < 0 || static_cast<int>(i) == selected) chosen.push_back(i);
  }

  // Plan every chosen scan and check its binary section header and record count against the
  // bytes present before anything is allocated.
  std::vector<ScanPlan> plans(count);
  std::uint64_t declared = 0;
  struct Section {
    std::uint64_t begin, end;
    std::size_t scan;
  };
  std::vector<Section> sections;
  for (std::size_t i : chosen) {
    const e57::ScanDescription& s = doc.scans[i];
    if (s.record_count == 0) {
      // libE57Format writes an empty scan's CompressedVector with fileOffset 0 (no section);
      // one that points somewhere must still have a valid header.
      if (s.file_offset != 0) e57::CompressedVectorReader(reader.pages(), s, reader.Label(i));
      continue;
    }
    plans[i] = reader.Plan(i);
    const e57::CompressedVectorReader check(reader.pages(), s, reader.Label(i));
    sections.push_back({check.section_begin(), check.section_end(), i});
    declared += s.record_count;
  }
  // Each section bounds its own scan's records; sections that overlap would let many scans claim
  // the same bytes (a small file declaring a huge cloud), so they are refused: then the declared
  // records of all scans together are bounded by the file's size.
  std::sort(sections.begin(), sections.end(),
            [](const Section& a, const Section& b) { return a.begin < b.begin; });
  for (std::size_t k = 1; k < sections.size(); ++k) {
    if (sections[k].begin < sections[k - 1].end) {
      const std::size_t a = std::min(sections[k - 1].scan, sections[k].scan);
      const std::size_t b = std::max(sections[k - 1].scan, sections[k].scan);
      throw InputError(fmt::format("malformed E57 file: the binary sections of {} and {} overlap",
                                   reader.Label(a), reader.Label(b)),
                       file.path());
    }
  }
  info.declared_points = declared;
  for (std::size_t i = 0; i < count; ++i) {
    const e57::ScanDescription& s = doc.scans[i];
    SubScanInfo sub;
    sub.name = s.name;
    sub.guid = s.guid;
    sub.records = s.record_count;
    sub.selected = selected < 0 || static_cast<int>(i) == selected;
    sub.rotation_wxyz = s.pose.rotation_wxyz;
    sub.translation = s.pose.translation;
    info.sub_scans.push_back(sub);
  }
  if (declared == 0) {
    throw InputError(selected < 0
                         ? fmt::format("E57 file has no points: its {} scan{} declare{} 0 records",
                                       count, count == 1 ? "" : "s", count == 1 ? "s" : "")
                         : fmt::format("E57 scan {} has no points (0 records)", selected),
                     file.path());
  }

  // Colour: from the file when a chosen scan has it; a scan without it among coloured ones gets
  // grey from its intensity (or mid-grey). Without any colour, the intensity of every scan feeds
  // the grey fallback of FinishScan when all of them have one.
  bool any_color = false, all_intensity = true;
  int color_bits = 0;
  for (std::size_t i : chosen) {
    if (doc.scans[i].record_count == 0) continue;
    any_color = any_color || plans[i].has_color();
    all_intensity = all_intensity && plans[i].intensity >= 0;
    color_bits = std::max(color_bits, plans[i].color_bits);
    if (plans[i].color_limits_guessed) {
      builder->Warn(
          fmt::format("E57 {}: colour fields without limits, read as 0..255", reader.Label(i)));
    }
  }
  const bool use_intensity = !any_color && all_intensity;
  if (any_color) {
    info.has_color = true;
    info.color_bits = color_bits;
    info.color_source = color_bits == 8    ? ColorSource::kRgb8
                        : color_bits == 16 ? ColorSource::kRgb16
                                           : ColorSource::kRgbFloat;
  }

  builder->CheckMemoryFor(declared);
  PointVector& points = builder->scan().cloud.points;
  points.reserve(declared);
  AdviseHugePages(points.data(), declared * sizeof(Point));
  if (use_intensity) intensity->reserve(declared);

  std::uint64_t invalid = 0;
  float ilo = 0, ihi = 0;
  for (std::size_t i : chosen) {
    const ScanPlan& plan = plans[i];
    const e57::ScanDescription& s = doc.scans[i];
    // Grey for a colourless scan in a coloured file: intensity over its limits, else mid-grey.
    double grey_lo = 0, grey_gain = 0;
    if (any_color && !plan.has_color() && s.record_count > 0) {
      std::optional<std::array<double, 2>> limits = s.intensity_limits;
      if (!limits && plan.intensity >= 0) limits = s.fields[plan.intensity].Range();
      if (limits) {
        grey_lo = (*limits)[0];
        grey_gain = 255.0 / ((*limits)[1] - (*limits)[0]);
      }
      builder->Warn(fmt::format("E57 {} has no colour among coloured scans: {}", reader.Label(i),
                                grey_gain > 0 ? "grey from its intensity" : "mid-grey"));
    }
    std::uint64_t kept = 0;
    invalid += reader.Decode(i, [&](const e57::Batch& batch) {
      for (std::size_t j = 0; j < batch.size; ++j) {
        std::uint8_t r = 0, g = 0, b = 0;
        if (batch.r != nullptr) {
          r = batch.r[j];
          g = batch.g[j];
          b = batch.b[j];
        } else if (any_color) {
          double u = 128;
          if (grey_gain > 0 && batch.intensity != nullptr) {
            u = std::clamp((batch.intensity[j] - grey_lo) * grey_gain, 0.0, 255.0);
          }
          r = g = b = static_cast<std::uint8_t>(u + 0.5);
        }
        if (!builder->Add(batch.x[j], batch.y[j], batch.z[j], r, g, b, batch.record[j])) continue;
        ++kept;
        if (use_intensity) {
          const float v = batch.intensity[j];
          if (intensity->empty()) ilo = ihi = v;
          ilo = std::min(ilo, v);
          ihi = std::max(ihi, v);
          intensity->push_back(v);
        }
      }
    });
    info.sub_scans[i].points = kept;
  }
  info.dropped += invalid;
  if (invalid > 0) {
    builder->Warn(
        fmt::format("{} E57 records marked invalid (cartesianInvalidState or "
                    "sphericalInvalidState not 0) dropped",
                    invalid));
  }
  if (points.empty() && invalid > 0) {
    throw InputError(
        fmt::format("E57 file has no valid points: all {} records are marked invalid", invalid),
        file.path());
  }
  // A constant intensity (PDAL's files hold 0 throughout) would make a flat grey cloud; the
  // height ramp is the more useful fallback then (as for LAS).
  if (use_intensity && !(ihi > ilo)) intensity->clear();
}

}  // namespace autotour::io
