#pragma once

// The tour recorder: the explorer's StepObserver, writing a tour's outputs into its directory
// DIR as the tour goes (docs/outputs.md describes every file):
//
//   trajectory.tum    one pose per step (trajectory.h), appended and flushed line by line
//   metrics.csv       one line per step (metrics.h), idem
//   diagnostics.csv   what the controller did at each step (metrics.h), idem
//   summary.json      rewritten atomically at the start (termination "running"), every
//                     summary_every steps and at the end (summary.h)
//   frames/NNNNNN.png with `frames`, one per step, NNNNNN = the step number
//   tour.mp4          with `video`, encoded by ffmpeg at Finish (video.h)
//   report.html       with `report`, written at Finish (report.h)
//   state.json        the checkpoint (checkpoint.h), rewritten atomically after every step
//
// Each file that exists is complete and valid even when the process is killed at any moment: the
// line files only ever hold whole lines, the whole-file outputs appear by rename. A killed run
// leaves a summary.json with "termination": "running" and "interrupted": true; a recorder
// destroyed without Finish (an exception unwound the run) rewrites it with termination "aborted".

#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "autotour/camera/pose5.h"
#include "autotour/cloud/point_cloud.h"
#include "autotour/control/explorer.h"
#include "autotour/control/smoothness.h"
#include "autotour/render/frame.h"
#include "autotour/tour/checkpoint.h"
#include "autotour/tour/frame_writer.h"
#include "autotour/tour/metrics.h"
#include "autotour/tour/output_dir.h"
#include "autotour/tour/report.h"
#include "autotour/tour/summary.h"

namespace autotour::tour {

// What to record, besides the always-written trajectory, metrics, diagnostics and summary.
struct RecordingOptions {
  double fps = 25.0;       // frames per second: trajectory time t = step / fps, and the video
  bool frames = false;     // write frames/NNNNNN.png
  bool video = false;      // encode tour.mp4 (H.264, needs the ffmpeg program)
  bool report = false;     // write report.html
  int summary_every = 25;  // steps between rewrites of summary.json (also after 5 s at most)
  int thumbnails = 6;      // frames shown in the report's strip
  int video_crf = 20;      // x264 constant rate factor (0 lossless .. 51; 18-23 is good)
  // True when usable (fps in (0, 1000], summary_every >= 1, thumbnails in [0, 64], video_crf in
  // [0, 51]); otherwise false with the reason in *why.
  bool Check(std::string* why) const;
};

// What a recorder continuing a stopped tour (`--resume`) starts from.
struct ResumeInput {
  Checkpoint checkpoint;            // DIR/state.json
  nlohmann::json previous_summary;  // DIR/summary.json as the stopped run left it
  // Renders the view at a pose: the frames (and report thumbnails) of steps before the
  // checkpoint that the stopped run did not write are rendered again.
  std::function<void(const Rigid3& cam_from_world, render::Frame* frame)> render;
};

// Writes a tour's outputs (see the top of this file). Not thread-safe: Record is called from the
// explorer's loop.
class TourRecorder {
 public:
  // Continues the tour in DIR from resume.checkpoint: the line files are cut to the checkpoint's
  // step count (lines beyond it come from a step whose state was not saved), frames of later
  // steps are removed and missing earlier ones rendered again, the statistics restored; then the
  // recorder appends as usual. `info` must describe the same options (the caller checks the
  // checkpoint's options hash). Throws InputError.
  TourRecorder(const std::string& dir, const ResumeInput& resume, const RecordingOptions& options,
               RunInfo info);
  // Prepares DIR (PrepareOutputDir: refuses a non-empty DIR unless `force`), opens the line
  // files, writes their headers and the first summary.json. With options.video, checks first that
  // ffmpeg is on PATH (InputError otherwise, before anything is written). Throws InputError.
  TourRecorder(const std::string& dir, bool force, const RecordingOptions& options, RunInfo info);
  // Without Finish, rewrites summary.json with termination "aborted" (never throws).
  ~TourRecorder();
  TourRecorder(const TourRecorder&) = delete;
  TourRecorder& operator=(const TourRecorder&) = delete;

  // Restarts the clock of the control loop (steps_per_second); the constructor starts it too.
  void StartLoop();

  // Records one step: a line in each line file, the frame (frames/ or the video's scratch
  // folder), the report's data, and summary.json every summary_every steps.
  void Record(const control::StepRecord& record, const render::Frame& frame);

  // An observer for Explorer::Run that calls Record. The recorder must outlive it.
  control::StepObserver Observer();

  // Writes state.json: the explorer's state after the last recorded step, with the recorder's
  // statistics. Call after Record of that step (the explorer's StateObserver does).
  void SaveCheckpoint(const control::ExplorerState& state);
  // A StateObserver for Explorer::Run that calls SaveCheckpoint.
  control::StateObserver CheckpointObserver();

  // Ends the tour: summary.json with the explorer's summary, then tour.mp4 (removing the scratch
  // frames) and report.html when asked, then summary.json again listing them. Throws InputError
  // when encoding fails (summary.json then says so in "video_error").
  void Finish(const control::ExplorerSummary& summary);

  // Steps recorded so far.
  int steps() const { return stats_.steps; }
  // The output directory DIR.
  const std::string& dir() const { return dir_; }
  // Running statistics of the recorded steps.
  const TourStatistics& statistics() const { return stats_; }
  // The summary.json as last written.
  const nlohmann::json& summary() const { return summary_; }

 private:
  std::string Path(std::string_view name) const;
  // The parts of both constructors after the line files are open.
  void OpenFramesDir();
  int ResumeFrames(const ResumeInput& resume, int steps);  // returns the frames rendered
  // From the stopped tour's metrics.csv (read once by the resuming constructor).
  void ResumeReport(const ResumeInput& resume, const CsvTable& metrics, int steps);
  void ResumeSmoothness(const CsvTable& metrics);
  // summary.json's object for a state (times and files filled in here).
  nlohmann::json BuildSummary(SummaryState state) const;
  void WriteSummary(const SummaryState& state);
  void KeepThumbnail(const control::StepRecord& record, const render::Frame& frame);

  std::string dir_;
  RecordingOptions options_;
  RunInfo info_;
  LineFile trajectory_, metrics_, diagnostics_;
  std::string frames_dir_;  // where PNGs go ("" = nowhere)
  TourStatistics stats_;
  control::SmoothnessTracker smoothness_;
  std::vector<control::StepRecord> records_;  // for the report
  std::vector<Thumbnail> thumbnails_;         // chosen steps, downscaled
  // The latest frame, full size (an interrupted tour's last view; thumbnailed at Finish).
  int last_step_ = -1, last_width_ = 0, last_height_ = 0;
  std::vector<std::uint8_t> last_rgb_;
  std::optional<TopDownMap> map_;
  std::chrono::steady_clock::time_point loop_start_, last_summary_;
  double record_seconds_ = 0.0;  // time spent in Record (part of the loop's wall time)
  int frames_queued_ = 0;
  int first_frame_step_ = -1;
  std::string started_at_;
  // For the checkpoint: the latest poses, the earlier sessions' loop time, the run's identity.
  std::deque<RecentPose> recent_;
  double control_offset_ = 0.0, record_offset_ = 0.0;
  int sessions_ = 1, frames_written_offset_ = 0;
  std::string options_hash_;
  nlohmann::json scene_id_;
  nlohmann::json summary_;
  bool finished_ = false;
  // Last member: destroyed first, so its queue is drained while the rest still exists.
  std::unique_ptr<FrameWriter> frame_writer_;
};

}  // namespace autotour::tour
