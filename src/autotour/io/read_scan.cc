#include "autotour/io/read_scan.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>

#include "autotour/core/mapped_file.h"
#include "autotour/io/readers.h"

namespace autotour::io {
namespace {

enum class Format { kPly, kPcd, kLas, kText, kUnknown };

std::string LowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext;
}

bool StartsWith(const InputBytes& f, const char* magic) {
  const std::size_t n = std::strlen(magic);
  return f.size() >= n && std::memcmp(f.chars(), magic, n) == 0;
}

Format Detect(const InputBytes& f) {
  const std::string ext = LowerExtension(f.path());
  if (StartsWith(f, "ply\n") || StartsWith(f, "ply\r") || StartsWith(f, "ply "))
    return Format::kPly;
  if (StartsWith(f, "LASF")) return Format::kLas;
  if (ext == ".laz") return Format::kLas;  // lets the LAS reader say what is wrong
  if (ext == ".pcd") return Format::kPcd;
  // PCD files without the .pcd extension: a header of '#' comments and VERSION/FIELDS lines.
  if (StartsWith(f, "# .PCD") || StartsWith(f, "VERSION") || StartsWith(f, "FIELDS")) {
    return Format::kPcd;
  }
  if (ext == ".ply") return Format::kPly;  // lets the PLY reader say what is wrong
  if (ext == ".las") return Format::kLas;
  if (ext == ".xyz" || ext == ".txt" || ext == ".pts" || ext == ".csv" || ext == ".asc" ||
      ext == ".xyzrgb" || ext == ".xyzn") {
    return Format::kText;
  }
  return Format::kUnknown;
}

}  // namespace

Scan ReadScan(const std::string& path, const ReadOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const MappedFile file(path);
  Scan scan = ReadScanFromBytes(file.bytes(), path, options);
  scan.info.load_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return scan;
}

Scan ReadScanFromBytes(std::span<const std::uint8_t> bytes, const std::string& name,
                       const ReadOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  Scan scan;
  scan.info.path = name;
  const InputBytes input(bytes, name);
  if (input.size() == 0) throw InputError("empty file", name);

  // PCD marks the missing returns of organised clouds with NaN (see ReadOptions::drop_invalid).
  const Format format = Detect(input);
  IntensityVector intensity{FileArenaAllocator<float>(options.point_storage)};
  CloudBuilder builder(&scan, options, /*nan_is_missing_return=*/format == Format::kPcd,
                       &intensity);
  switch (format) {
    case Format::kPly: ReadPly(input, &builder, &intensity); break;
    case Format::kLas: ReadLas(input, &builder, &intensity); break;
    case Format::kText: ReadText(input, &builder, &intensity); break;
    case Format::kPcd: ReadPcd(input, &builder, &intensity); break;
    case Format::kUnknown:
      throw InputError(
          "unknown point-cloud format (expected PLY, PCD, LAS, or text .xyz/.txt/.pts/.csv)", name);
  }
  FinishScan(&builder, intensity);
  scan.info.load_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return scan;
}

}  // namespace autotour::io
