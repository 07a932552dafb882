#pragma once

// Reading scans: one entry point, ReadScan(), for every supported format (PLY, PCD, LAS, E57,
// text: XYZ/XYZRGB/PTS/CSV), into one PointCloud (see cloud/point_cloud.h). The format is
// recognised from the file's first bytes, then from its extension (text formats).
//
// Every failure is an InputError naming what is wrong, with the path as `where`; nothing is
// allocated from a header's counts before they are checked against the file size.

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "autotour/cloud/point_cloud.h"

namespace autotour::io {

struct ReadOptions {
  // Non-finite coordinates (NaN/Inf) are an error, except NaN in PCD files, where they mark the
  // missing returns of organised clouds and are always dropped (and counted). With
  // drop_invalid = true, non-finite points of every format are dropped and counted instead.
  bool drop_invalid = false;
  // Anomalies that are normally warnings (a LAS header point count that disagrees with the file,
  // a VLR count that overruns the point data) become errors.
  bool strict = false;
  // Where the point array goes; null: the heap. With an arena (core/file_arena.h) the points of a
  // big scan (and the intensities of one without colour) live in file-backed memory that the
  // kernel can write back and drop (the LOD build reads so, into the cache's directory). If that
  // directory's disk lacks the room, they go to the heap instead (with a warning).
  std::shared_ptr<FileArena> point_storage = nullptr;
  // E57 files hold several scans (data3D), each in its own frame: -1 reads them all, each moved
  // by its pose into one cloud; N >= 0 reads scan N alone (0-based, in the order `info` lists
  // them; out of range is an error naming how many there are). Other formats refuse N >= 0.
  int e57_scan = -1;

  bool Check(std::string* why) const {
    if (e57_scan < -1) {
      *why = "--scan must be 0 or more (or -1: all scans), not " + std::to_string(e57_scan);
      return false;
    }
    return true;
  }
};

// One scan of a file that holds several (E57's data3D entries).
struct SubScanInfo {
  std::string name;
  std::string guid;
  std::uint64_t records = 0;  // records the file declares for it
  std::uint64_t points = 0;   // points kept from it (0 when it was not selected)
  bool selected = true;       // read (ReadOptions::e57_scan)
  // Its pose, world_from_scan: world = R(q) * p + t, q = (w, x, y, z) as in the file.
  std::array<double, 4> rotation_wxyz = {1, 0, 0, 0};
  std::array<double, 3> translation = {0, 0, 0};
};

// What a reader found out about the file, beside the points themselves.
struct ScanInfo {
  std::string path;
  std::string format;                 // e.g. "ply binary_little_endian", "pcd binary_compressed",
                                      //      "las 1.2 pdrf 3", "text xyzrgb", "text pts",
                                      //      "e57 1.0 (3 scans)"
  std::uint64_t declared_points = 0;  // what the header claims (0 if the format has no count)
  std::uint64_t points = 0;           // points loaded
  std::uint64_t dropped = 0;          // non-finite points dropped
  bool has_color = false;             // colour came from the file (not a fallback)
  int color_bits = 0;                 // 8 or 16 (bits of the stored colour values), 32 for float
                                      // colours, 0 without colour
  ColorSource color_source = ColorSource::kHeightRamp;
  std::vector<std::string> warnings;   // anomalies that were handled (also logged)
  std::vector<SubScanInfo> sub_scans;  // E57: the file's scans, in file order (else empty)
  double load_seconds = 0.0;           // wall time of the whole read
};

struct Scan {
  PointCloud cloud;
  ScanInfo info;
};

// Reads a scan. Throws InputError on any unreadable, malformed or unsupported input.
Scan ReadScan(const std::string& path, const ReadOptions& options = {});

// Reads a scan held in memory (the same dispatch and readers as ReadScan). `name` stands for the
// path: the text formats are recognised by its extension, and it is the `where` of errors. Used by
// the fuzz targets (fuzz/) and by tests that build inputs in memory.
Scan ReadScanFromBytes(std::span<const std::uint8_t> bytes, const std::string& name,
                       const ReadOptions& options = {});

}  // namespace autotour::io
