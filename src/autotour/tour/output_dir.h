#pragma once

// The output directory of a tour and the two ways its files are written so that every file that
// exists is complete and valid, even when the process is killed at any moment (docs/outputs.md):
//  * append-only text files (trajectory.tum, metrics.csv, diagnostics.csv) grow by whole lines,
//    each line one write(2) to the file descriptor (no user-space buffer that a kill would lose
//    half of);
//  * whole-file outputs (summary.json, report.html, tour.mp4) are written to "<name>.tmp",
//    fsync'ed and renamed over the old file, so a reader sees the previous or the new version.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace autotour::tour {

// The names written into DIR (docs/outputs.md).
inline constexpr std::string_view kTrajectoryFile = "trajectory.tum";
inline constexpr std::string_view kMetricsFile = "metrics.csv";
inline constexpr std::string_view kDiagnosticsFile = "diagnostics.csv";
inline constexpr std::string_view kSummaryFile = "summary.json";
inline constexpr std::string_view kFramesDir = "frames";
inline constexpr std::string_view kVideoFile = "tour.mp4";
inline constexpr std::string_view kReportFile = "report.html";
// The checkpoint that `--resume` continues from (tour/checkpoint.h).
inline constexpr std::string_view kStateFile = "state.json";
// Where --video puts its frames when --frames is off (removed after encoding).
inline constexpr std::string_view kTempFramesDir = ".frames.tmp";

// Every entry of DIR that a tour owns (the files above and their ".tmp" siblings): what --force
// replaces. Anything else in DIR is left alone.
std::vector<std::string> OwnedEntries();

// Makes `dir` ready for a new tour. A missing directory is created (with its parents). An existing
// empty directory is used as it is. An existing non-empty directory is refused with
// InputError("output directory is not empty (use --force to replace its tour files)", dir) unless
// `force`, in which case only OwnedEntries() are removed. A path that exists and is not a
// directory is always refused.
void PrepareOutputDir(const std::string& dir, bool force);

// The checks of PrepareOutputDir without touching anything (to refuse a run before loading a
// large scan): InputError when `dir` exists and is not a directory, or is a non-empty directory
// and not `force`.
void CheckOutputDir(const std::string& dir, bool force);

// Writes `bytes` to `path` atomically: "<path>.tmp", fsync, rename over `path`, fsync of the
// parent directory. Throws InputError(what, path) on any failure (the .tmp is removed). With
// sync = false, no fsync: still atomic against a killed process (the page cache survives it), not
// against a power loss (the checkpoint, rewritten every step, takes this way).
void WriteFileAtomic(const std::string& path, std::string_view bytes, bool sync = true);

// Cuts the text file `path` after its first `lines` lines ('\n'-terminated); returns the number of
// lines (or partial last line) removed. Throws InputError(what, path) when it has fewer lines.
int TruncateToLines(const std::string& path, std::int64_t lines);

// Renames `from` to `to` and fsyncs the parent directory of `to` (InputError on failure).
void RenameDurably(const std::string& from, const std::string& to);

// An append-only file of whole lines. Append() issues one write(2) per call (retrying on EINTR
// and short writes), so a killed process leaves whole lines only, except in the practically
// impossible case of a kill inside that single system call. Not copyable.
class LineFile {
 public:
  LineFile() = default;
  // Creates (truncates) `path`, or with `append` opens it to append after its existing lines.
  // Throws InputError(what, path).
  explicit LineFile(const std::string& path, bool append = false);
  ~LineFile();
  LineFile(LineFile&& other) noexcept;
  LineFile& operator=(LineFile&& other) noexcept;
  LineFile(const LineFile&) = delete;
  LineFile& operator=(const LineFile&) = delete;

  // Appends `lines` (one or more lines, each ending in '\n'). Throws InputError(what, path).
  void Append(std::string_view lines);
  // True between construction from a path and destruction (or a move away).
  bool is_open() const { return fd_ >= 0; }
  // The file's path.
  const std::string& path() const { return path_; }

 private:
  int fd_ = -1;
  std::string path_;
};

}  // namespace autotour::tour
