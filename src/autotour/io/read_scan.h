#pragma once

// Reading scans: one entry point, ReadScan(), for every supported format (PLY, PCD, LAS, text:
// XYZ/XYZRGB/PTS/CSV), into one PointCloud (see cloud/point_cloud.h). The format is recognised
// from the file's first bytes, then from its extension (text formats).
//
// Every failure is an InputError naming what is wrong, with the path as `where`; nothing is
// allocated from a header's counts before they are checked against the file size.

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

  bool Check(std::string* why) const { return true; }
};

// What a reader found out about the file, beside the points themselves.
struct ScanInfo {
  std::string path;
  std::string format;                 // e.g. "ply binary_little_endian", "pcd binary_compressed",
                                      //      "las 1.2 pdrf 3", "text xyzrgb", "text pts"
  std::uint64_t declared_points = 0;  // what the header claims (0 if the format has no count)
  std::uint64_t points = 0;           // points loaded
  std::uint64_t dropped = 0;          // non-finite points dropped
  bool has_color = false;             // colour came from the file (not a fallback)
  int color_bits = 0;                 // 8 or 16 (bits of the stored colour values), 32 for float
                                      // colours, 0 without colour
  ColorSource color_source = ColorSource::kHeightRamp;
  std::vector<std::string> warnings;  // anomalies that were handled (also logged)
  double load_seconds = 0.0;          // wall time of the whole read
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
