#include "autotour/tour/recorder.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>

#include "autotour/core/error.h"
#include "autotour/core/logging.h"
#include "autotour/tour/metrics.h"
#include "autotour/tour/trajectory.h"
#include "autotour/tour/video.h"

namespace autotour::tour {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// Most seconds between two rewrites of summary.json while the tour runs.
constexpr double kSummaryMaxSeconds = 5.0;

}  // namespace

bool RecordingOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (!(std::isfinite(fps) && fps > 0.0 && fps <= 1000.0)) return fail("fps must be in (0, 1000]");
  if (summary_every < 1) return fail("summary_every must be >= 1 (steps)");
  if (thumbnails < 0 || thumbnails > 64) return fail("thumbnails must be in [0, 64]");
  if (video_crf < 0 || video_crf > 51) return fail("video_crf must be in [0, 51]");
  return true;
}

TourRecorder::TourRecorder(const std::string& dir, bool force, const RecordingOptions& options,
                           RunInfo info)
    : dir_(dir), options_(options), info_(std::move(info)) {
  std::string why;
  if (!options_.Check(&why)) throw InputError(why, "recording options");
  // Before anything is written: a tour that cannot make its video should not run for an hour.
  if (options_.video && !FindProgram("ffmpeg")) {
    throw InputError(
        "ffmpeg not found on PATH, needed for the video (install the Debian package "
        "ffmpeg: scripts/install_deps.sh)",
        "--video");
  }
  PrepareOutputDir(dir_, force);
  trajectory_ = LineFile(Path(kTrajectoryFile));
  metrics_ = LineFile(Path(kMetricsFile));
  metrics_.Append(kMetricsHeader);
  diagnostics_ = LineFile(Path(kDiagnosticsFile));
  diagnostics_.Append(kDiagnosticsHeader);
  if (options_.frames) {
    frames_dir_ = Path(kFramesDir);
  } else if (options_.video) {
    frames_dir_ = Path(kTempFramesDir);
  }
  if (!frames_dir_.empty()) {
    std::error_code ec;
    fs::create_directories(frames_dir_, ec);
    if (ec) throw InputError("cannot create the frames folder: " + ec.message(), frames_dir_);
    frame_writer_ = std::make_unique<FrameWriter>();
  }
  if (options_.report && info_.cloud != nullptr) {
    map_ = ComputeTopDownMap(*info_.cloud, info_.frame);
  }
  info_.cloud = nullptr;  // not kept: the recorder may outlive the scan
  started_at_ = UtcNow();
  StartLoop();
  SummaryState state;
  WriteSummary(state);
}

TourRecorder::~TourRecorder() {
  if (finished_) return;
  try {
    SummaryState state;
    state.termination = "aborted";
    state.interrupted = true;
    WriteSummary(state);
  } catch (...) {
    // Never throw from a destructor; the last periodic summary stays (termination "running").
  }
}

std::string TourRecorder::Path(std::string_view name) const {
  return (fs::path(dir_) / std::string(name)).string();
}

void TourRecorder::StartLoop() {
  loop_start_ = Clock::now();
  last_summary_ = loop_start_;
  record_seconds_ = 0.0;
}

nlohmann::json TourRecorder::BuildSummary(SummaryState state) const {
  if (!state.finished) {
    state.control_seconds = Seconds(Clock::now() - loop_start_);
    state.phase_switches = stats_.phase_changes;
  }
  state.record_seconds = record_seconds_;
  state.started_at = started_at_;
  state.updated_at = UtcNow();
  if (state.files.empty()) {
    state.files = {
        {"trajectory", std::string(kTrajectoryFile)},
        {"metrics", std::string(kMetricsFile)},
        {"diagnostics", std::string(kDiagnosticsFile)},
        {"frames", options_.frames ? nlohmann::json(std::string(kFramesDir)) : nullptr},
        {"frames_written", options_.frames && frame_writer_ ? frame_writer_->written() : 0},
        {"video", nullptr},
        {"report", nullptr}};
  }
  return MakeSummary(stats_, state, info_);
}

void TourRecorder::WriteSummary(const SummaryState& state) {
  summary_ = BuildSummary(state);
  WriteFileAtomic(Path(kSummaryFile), summary_.dump(2) + "\n");
  last_summary_ = Clock::now();
}

void TourRecorder::KeepThumbnail(const control::StepRecord& record, const render::Frame& frame) {
  if (!options_.report || options_.thumbnails == 0) return;
  // Evenly spread over the planned steps: steps round(i (P - 1) / (K - 1)), i = 0 .. K - 1.
  const int k = options_.thumbnails;
  const int planned = std::max(info_.planned_steps, 1);
  const int index = stats_.steps - 1;  // this record's position in the tour
  bool wanted = false;
  for (int i = 0; i < k && !wanted; ++i) {
    const int target =
        k == 1 ? 0
               : static_cast<int>(std::lround(static_cast<double>(i) * (planned - 1) / (k - 1)));
    wanted = target == index;
  }
  if (wanted) {
    thumbnails_.push_back(MakeThumbnail(record.step, frame));
  } else if (frame.width > 0 && frame.rgb.size() >= frame.pixels() * 3) {
    last_step_ = record.step;
    last_width_ = frame.width;
    last_height_ = frame.height;
    last_rgb_.assign(frame.rgb.begin(), frame.rgb.begin() + frame.pixels() * 3);
  }
}

void TourRecorder::Record(const control::StepRecord& record, const render::Frame& frame) {
  AT_CHECK_MSG(!finished_, "Record after Finish");
  const Clock::time_point t0 = Clock::now();
  if (stats_.steps > 0 && record.step != stats_.last_step + 1) {
    spdlog::warn("tour: step {} follows step {} (frames of the video must be consecutive)",
                 record.step, stats_.last_step);
  }
  const double t = record.step / options_.fps;
  trajectory_.Append(FormatTumLine(TumPoseFromCamFromWorld(t, record.cam_from_world)));
  metrics_.Append(FormatMetricsLine(record));
  diagnostics_.Append(FormatDiagnosticsLine(record, frame.Coverage()));
  if (frame_writer_ && frame.width > 0 && frame.rgb.size() >= frame.pixels() * 3) {
    frame_writer_->Push(
        (fs::path(frames_dir_) / fmt::format("{:06d}.png", record.step)).string(), frame.width,
        frame.height,
        std::vector<std::uint8_t>(frame.rgb.begin(), frame.rgb.begin() + frame.pixels() * 3));
    if (first_frame_step_ < 0) first_frame_step_ = record.step;
    ++frames_queued_;
  }
  stats_.Add(record);
  if (options_.report) records_.push_back(record);
  KeepThumbnail(record, frame);
  const Clock::time_point t1 = Clock::now();
  record_seconds_ += Seconds(t1 - t0);
  if (stats_.steps % options_.summary_every == 0 ||
      Seconds(t1 - last_summary_) > kSummaryMaxSeconds) {
    WriteSummary(SummaryState{});
  }
}

control::StepObserver TourRecorder::Observer() {
  return [this](const control::StepRecord& record, const render::Frame& frame) {
    Record(record, frame);
  };
}

void TourRecorder::Finish(const control::ExplorerSummary& summary) {
  AT_CHECK_MSG(!finished_, "Finish called twice");
  SummaryState state;
  state.termination = summary.termination.empty() ? "steps" : summary.termination;
  state.interrupted = summary.interrupted;
  state.finished = true;
  state.control_seconds =
      summary.control_seconds > 0.0 ? summary.control_seconds : Seconds(Clock::now() - loop_start_);
  state.phase_switches = summary.phase_switches;
  finished_ = true;  // from here on the destructor leaves summary.json alone
  if (frame_writer_) frame_writer_->Flush();  // every frame on disk (throws a write error)
  WriteSummary(state);
  nlohmann::json files = summary_["files"];

  std::optional<InputError> video_error;
  if (options_.video) {
    if (frames_queued_ == 0) {
      spdlog::warn("tour: no frames were recorded, no video");
    } else {
      try {
        VideoOptions video;
        video.fps = options_.fps;
        video.crf = options_.video_crf;
        EncodeVideo(frames_dir_, first_frame_step_, Path(kVideoFile), video);
        files["video"] = std::string(kVideoFile);
        files["video_frames"] = frames_queued_;
      } catch (const InputError& e) {
        video_error = e;
        files["video_error"] = FormatInputError(e);
      }
    }
    if (!options_.frames) {
      std::error_code ec;
      fs::remove_all(frames_dir_, ec);
    }
  }
  if (options_.report) {
    ReportInput input;
    input.records = records_;
    input.thumbnails = thumbnails_;
    if (last_step_ >= 0 && (thumbnails_.empty() || thumbnails_.back().step < last_step_)) {
      input.thumbnails.push_back(
          MakeThumbnail(last_step_, last_width_, last_height_, last_rgb_.data()));
    }
    input.map = map_ ? &*map_ : nullptr;
    input.frame = info_.frame;
    input.flow_target = info_.flow_target;
    input.fps = options_.fps;
    files["report"] = std::string(kReportFile);
    state.files = files;
    input.summary = BuildSummary(state);  // as it is written below
    WriteFileAtomic(Path(kReportFile), RenderReportHtml(input));
  }
  state.files = files;
  WriteSummary(state);
  if (video_error) throw *video_error;
}

}  // namespace autotour::tour
