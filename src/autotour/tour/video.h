#pragma once

// tour.mp4: the frames encoded as H.264 (libx264, yuv420p, +faststart: plays in every browser
// and player) by the `ffmpeg` program (Debian package ffmpeg, scripts/install_deps.sh). Running
// the program, rather than linking libavcodec, keeps the build light and the encoder replaceable.

#include <optional>
#include <string>
#include <vector>

namespace autotour::tour {

// The absolute path of an executable found on $PATH, or nullopt.
std::optional<std::string> FindProgram(const std::string& name);

// Result of RunProgram.
struct ProgramResult {
  int exit_code = -1;      // exit status, or 128 + signal when killed by one
  std::string output;      // stdout
  std::string error_tail;  // the last line of stderr (for one-line error messages)
};

// Runs argv[0] (looked up on $PATH) with stdin from /dev/null, capturing stdout and stderr, and
// waits for it. Throws InputError(what, argv[0]) when it cannot be started.
ProgramResult RunProgram(const std::vector<std::string>& argv);

// What EncodeVideo needs.
struct VideoOptions {
  double fps = 25.0;  // frame rate
  int crf = 20;       // x264 constant rate factor
  std::string preset = "medium";
};

// Encodes `frames_dir`/%06d.png, numbers first_number, first_number + 1, ..., into `output`
// (H.264 MP4, width and height padded to even numbers as yuv420p requires), writing
// "<output>.tmp" and renaming it. Throws InputError("ffmpeg not found ...", "--video") when the
// program is missing, InputError("ffmpeg failed: <its last error line>", output) when it fails.
void EncodeVideo(const std::string& frames_dir, int first_number, const std::string& output,
                 const VideoOptions& options);

// The number of video frames of a media file, by ffprobe (decoding it); nullopt when ffprobe is
// missing or fails.
std::optional<int> CountVideoFrames(const std::string& path);

}  // namespace autotour::tour
