#include "autotour/tour/recorder.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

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

// What identifies the scan a tour runs on (kept in the checkpoint).
nlohmann::json SceneIdentity(const nlohmann::json& scene) {
  nlohmann::json id = nlohmann::json::object();
  for (const char* key : {"path", "bytes", "points", "bbox_min", "bbox_max"}) {
    if (scene.is_object() && scene.contains(key)) id[key] = scene[key];
  }
  return id;
}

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

namespace {

// The options, and ffmpeg when there will be a video: before anything is written, since a tour
// that cannot make its video should not run for an hour.
void CheckOptions(const RecordingOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why, "recording options");
  if (options.video && !FindProgram("ffmpeg")) {
    throw InputError(
        "ffmpeg not found on PATH, needed for the video (install the Debian package "
        "ffmpeg: scripts/install_deps.sh)",
        "--video");
  }
}

}  // namespace

TourRecorder::TourRecorder(const std::string& dir, bool force, const RecordingOptions& options,
                           RunInfo info)
    : dir_(dir), options_(options), info_(std::move(info)) {
  CheckOptions(options_);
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
  OpenFramesDir();
  started_at_ = UtcNow();
  options_hash_ = OptionsHash(info_.options);
  scene_id_ = SceneIdentity(info_.scene);
  StartLoop();
  SummaryState state;
  WriteSummary(state);
}

TourRecorder::TourRecorder(const std::string& dir, const ResumeInput& resume,
                           const RecordingOptions& options, RunInfo info)
    : dir_(dir), options_(options), info_(std::move(info)) {
  CheckOptions(options_);
  const Checkpoint& c = resume.checkpoint;
  const int steps = c.explorer.next_step;
  // Lines beyond the checkpoint come from a step whose state was not saved: drop them.
  int dropped = TruncateToLines(Path(kTrajectoryFile), steps);
  dropped = std::max(dropped, TruncateToLines(Path(kMetricsFile), steps + 1));
  dropped = std::max(dropped, TruncateToLines(Path(kDiagnosticsFile), steps + 1));
  if (dropped > 0) {
    spdlog::info("resume: dropped {} line(s) of the step after the checkpoint (step {})", dropped,
                 steps);
  }
  // The video and report of the stopped run describe a partial tour: Finish writes them again.
  for (std::string_view name : {kVideoFile, kReportFile}) {
    std::error_code ec;
    fs::remove(Path(name), ec);
  }
  trajectory_ = LineFile(Path(kTrajectoryFile), /*append=*/true);
  metrics_ = LineFile(Path(kMetricsFile), /*append=*/true);
  diagnostics_ = LineFile(Path(kDiagnosticsFile), /*append=*/true);
  stats_ = c.statistics;
  control_offset_ = c.control_seconds;
  record_offset_ = c.record_seconds;
  sessions_ = c.sessions + 1;
  recent_.assign(c.recent.begin(), c.recent.end());
  options_hash_ = OptionsHash(info_.options);
  scene_id_ = SceneIdentity(info_.scene);
  OpenFramesDir();
  const int rendered = ResumeFrames(resume, steps);
  if (steps > 0) {
    // metrics.csv as written (rounded to its decimals), read once for both.
    const CsvTable metrics = ReadCsv(Path(kMetricsFile));
    AT_CHECK(static_cast<int>(metrics.rows.size()) == steps);
    ResumeReport(resume, metrics, steps);
    ResumeSmoothness(metrics);
  }
  info_.cloud = nullptr;
  started_at_ = resume.previous_summary.value("started_at", UtcNow());
  info_.resume = {{"sessions", sessions_},
                  {"resumed_at_step", steps},
                  {"lines_dropped", dropped},
                  {"frames_rendered", rendered}};
  StartLoop();
  WriteSummary(SummaryState{});
}

void TourRecorder::OpenFramesDir() {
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
}

int TourRecorder::ResumeFrames(const ResumeInput& resume, int steps) {
  if (frames_dir_.empty()) return 0;
  // Frames of steps at or after the checkpoint (and half-written .tmp files) go.
  std::error_code ec;
  std::vector<bool> present(static_cast<std::size_t>(steps), false);
  for (const auto& entry : fs::directory_iterator(frames_dir_, ec)) {
    const std::string name = entry.path().filename().string();
    int step = -1;
    const bool png = name.size() == 10 && name.ends_with(".png") &&
                     std::sscanf(name.c_str(), "%6d.png", &step) == 1;
    if (png && step >= 0 && step < steps) {
      present[static_cast<std::size_t>(step)] = true;
    } else {
      fs::remove(entry.path(), ec);
    }
  }
  // Frames the stopped run had queued but not written: rendered again, from the exact pose when
  // the checkpoint has it, else from trajectory.tum (6 decimals).
  std::vector<TumPose> tum;
  int rendered = 0, from_tum = 0;
  render::Frame frame;
  for (int k = 0; k < steps; ++k) {
    if (present[static_cast<std::size_t>(k)]) continue;
    AT_CHECK_MSG(static_cast<bool>(resume.render), "ResumeInput.render is required");
    Rigid3 cam_from_world;
    const auto it = std::find_if(recent_.begin(), recent_.end(),
                                 [k](const RecentPose& p) { return p.step == k; });
    if (it != recent_.end()) {
      cam_from_world = it->cam_from_world;
    } else {
      if (tum.empty()) tum = ReadTum(Path(kTrajectoryFile));
      AT_CHECK(k < static_cast<int>(tum.size()));
      cam_from_world = CamFromWorldFromTumPose(tum[static_cast<std::size_t>(k)]);
      ++from_tum;
    }
    resume.render(cam_from_world, &frame);
    frame_writer_->Push(
        (fs::path(frames_dir_) / fmt::format("{:06d}.png", k)).string(), frame.width, frame.height,
        std::vector<std::uint8_t>(frame.rgb.begin(), frame.rgb.begin() + frame.pixels() * 3));
    ++rendered;
  }
  frame_writer_->Flush();
  if (rendered > 0)
    spdlog::info("resume: rendered {} frame(s) the stopped run had not written", rendered);
  if (from_tum > 0) {
    spdlog::warn("resume: {} of them from trajectory.tum's poses (6 decimals), not the exact ones",
                 from_tum);
  }
  // written() counts the frames rendered here; the offset counts those found on disk.
  frames_written_offset_ = steps - frame_writer_->written();
  frames_queued_ = steps;
  first_frame_step_ = steps > 0 ? 0 : -1;
  return rendered;
}

void TourRecorder::ResumeSmoothness(const CsvTable& metrics) {
  const int x = metrics.Column("x"), pan = metrics.Column("pan_deg"),
            cosine = metrics.Column("flow_cosine");
  if (x < 0 || pan < 0 || cosine < 0) return;  // an older tour's file: no figures for its steps
  auto at = [](const std::vector<std::string>& row, int c) {
    return std::strtod(row[static_cast<std::size_t>(c)].c_str(), nullptr);
  };
  for (const auto& row : metrics.rows) {
    Pose5 q;
    q.eye = {at(row, x), at(row, x + 1), at(row, x + 2)};
    q.pan = DegToRad(at(row, pan));
    q.tilt = DegToRad(at(row, pan + 1));
    const std::string& c = row[static_cast<std::size_t>(cosine)];
    smoothness_.Add(q.eye, AxesInWorld(q, info_.frame).forward,
                    c.empty() ? std::numeric_limits<double>::quiet_NaN() : at(row, cosine));
  }
}

void TourRecorder::ResumeReport(const ResumeInput& resume, const CsvTable& metrics, int steps) {
  if (!options_.report || steps == 0) return;
  // The report's per-step data, from the line files (as written: rounded to their decimals).
  const CsvTable diagnostics = ReadCsv(Path(kDiagnosticsFile));
  const std::vector<TumPose> tum = ReadTum(Path(kTrajectoryFile));
  AT_CHECK(static_cast<int>(metrics.rows.size()) == steps &&
           static_cast<int>(diagnostics.rows.size()) == steps &&
           static_cast<int>(tum.size()) == steps);
  auto number = [](const std::vector<std::string>& row, const CsvTable& t, const char* name) {
    const int c = t.Column(name);
    return c >= 0 ? std::strtod(row[static_cast<std::size_t>(c)].c_str(), nullptr) : 0.0;
  };
  for (int k = 0; k < steps; ++k) {
    const auto& m = metrics.rows[static_cast<std::size_t>(k)];
    const auto& d = diagnostics.rows[static_cast<std::size_t>(k)];
    control::StepRecord r;
    r.step = k;
    r.phase = control::ParsePhase(m[static_cast<std::size_t>(metrics.Column("phase"))])
                  .value_or(control::Phase::kMax);
    r.entropy = number(m, metrics, "entropy");
    r.obstacle_cost = number(m, metrics, "obstacle_cost");
    r.obstacles = static_cast<std::int64_t>(number(m, metrics, "obstacles"));
    r.flow_mean = number(m, metrics, "flow_mean");
    r.step_length = number(m, metrics, "step_length");
    r.surface_seen = number(m, metrics, "surface_seen");
    r.pose.eye = {number(m, metrics, "x"), number(m, metrics, "y"), number(m, metrics, "z")};
    r.pose.pan = DegToRad(number(m, metrics, "pan_deg"));
    r.pose.tilt = DegToRad(number(m, metrics, "tilt_deg"));
    r.cam_from_world = CamFromWorldFromTumPose(tum[static_cast<std::size_t>(k)]);
    r.diagnostics.damped = number(d, diagnostics, "damped") != 0.0;
    r.diagnostics.gradient_fallback = number(d, diagnostics, "gradient_fallback") != 0.0;
    r.diagnostics.flow_clamped = number(d, diagnostics, "flow_clamped") != 0.0;
    r.diagnostics.safety_clamped = number(d, diagnostics, "safety_clamped") != 0.0;
    r.diagnostics.lambda = number(d, diagnostics, "lambda");
    r.diagnostics.scale = number(d, diagnostics, "scale");
    r.nearest_obstacle = number(d, diagnostics, "nearest_obstacle");
    {
      // Empty where undefined (the first step): NaN, a gap in the report's plot.
      const int c = metrics.Column("flow_cosine");
      if (c >= 0 && static_cast<std::size_t>(c) < m.size() &&
          !m[static_cast<std::size_t>(c)].empty()) {
        r.flow_cosine = std::strtod(m[static_cast<std::size_t>(c)].c_str(), nullptr);
      }
    }
    r.coverage = number(d, diagnostics, "coverage");
    {
      const int c = diagnostics.Column("above_floor");
      if (c >= 0 && static_cast<std::size_t>(c) < d.size() &&
          !d[static_cast<std::size_t>(c)].empty()) {
        r.above_floor = std::strtod(d[static_cast<std::size_t>(c)].c_str(), nullptr);
      }
    }
    records_.push_back(r);
  }
  // The thumbnails of the steps already done, rendered again.
  if (options_.thumbnails > 0 && resume.render) {
    const int k = options_.thumbnails;
    const int planned = std::max(info_.planned_steps, 1);
    render::Frame frame;
    for (int i = 0; i < k; ++i) {
      const int target =
          k == 1 ? 0
                 : static_cast<int>(std::lround(static_cast<double>(i) * (planned - 1) / (k - 1)));
      if (target >= steps || (!thumbnails_.empty() && thumbnails_.back().step == target)) continue;
      resume.render(records_[static_cast<std::size_t>(target)].cam_from_world, &frame);
      thumbnails_.push_back(MakeThumbnail(target, frame));
    }
  }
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

void TourRecorder::SaveCheckpoint(const control::ExplorerState& state) {
  Checkpoint c;
  c.explorer = state;
  c.statistics = stats_;
  c.recent.assign(recent_.begin(), recent_.end());
  c.control_seconds = control_offset_ + Seconds(Clock::now() - loop_start_);
  c.record_seconds = record_offset_ + record_seconds_;
  c.sessions = sessions_;
  c.options_hash = options_hash_;
  c.scene = scene_id_;
  // No fsync: atomic against a kill, and cheap enough for every step (docs/outputs.md).
  WriteFileAtomic(Path(kStateFile), CheckpointToJson(c).dump() + "\n", /*sync=*/false);
}

control::StateObserver TourRecorder::CheckpointObserver() {
  return [this](const control::ExplorerState& state) { SaveCheckpoint(state); };
}

void TourRecorder::StartLoop() {
  loop_start_ = Clock::now();
  last_summary_ = loop_start_;
  record_seconds_ = 0.0;
}

nlohmann::json TourRecorder::BuildSummary(SummaryState state) const {
  if (!state.finished) {
    state.control_seconds = control_offset_ + Seconds(Clock::now() - loop_start_);
    state.phase_switches = stats_.phase_changes;
  }
  state.record_seconds = record_offset_ + record_seconds_;
  state.started_at = started_at_;
  state.updated_at = UtcNow();
  if (state.files.empty()) {
    state.files = {
        {"trajectory", std::string(kTrajectoryFile)},
        {"metrics", std::string(kMetricsFile)},
        {"diagnostics", std::string(kDiagnosticsFile)},
        {"frames", options_.frames ? nlohmann::json(std::string(kFramesDir)) : nullptr},
        {"frames_written",
         options_.frames && frame_writer_ ? frames_written_offset_ + frame_writer_->written() : 0},
        {"video", nullptr},
        {"report", nullptr}};
  }
  state.smoothness = smoothness_.Figures();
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
  smoothness_.Add(record.pose.eye, AxesInWorld(record.pose, info_.frame).forward,
                  record.flow_cosine);
  recent_.push_back({record.step, record.cam_from_world});
  if (static_cast<int>(recent_.size()) > kRecentPoses) recent_.pop_front();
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
  state.termination = control::ToString(summary.termination);
  state.interrupted = summary.interrupted;
  state.finished = true;
  state.control_seconds =
      control_offset_ + (summary.control_seconds > 0.0 ? summary.control_seconds
                                                       : Seconds(Clock::now() - loop_start_));
  state.phase_switches = summary.phase_switches;
  state.goals = summary.goals;
  state.goals_reached = summary.goals_reached;
  state.near_start_voxels = summary.near_start_voxels;
  state.near_start_seen = summary.near_start_seen;
  finished_ = true;  // from here on the destructor leaves summary.json alone
  if (frame_writer_) frame_writer_->Flush();  // every frame on disk (throws a write error)
  // While the video and the report are written the summary says finished: false with the loop's
  // termination and interrupted as they will stay: a kill now leaves a tour that `--resume`
  // finishes (it writes the outputs again without stepping), never one that looks complete
  // without its video or report. The scratch frames stay until the last summary is written.
  state.finished = false;
  WriteSummary(state);
  state.finished = true;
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
    CoverageOverlay coverage;
    if (!summary.surface_seen.empty() || !summary.surface_unseen.empty()) {
      const double voxel = info_.scene.contains("surface_voxels")
                               ? info_.scene["surface_voxels"].value("voxel", 0.0)
                               : 0.0;
      coverage =
          ComputeCoverageOverlay(summary.surface_seen, summary.surface_unseen, info_.frame, voxel);
      input.coverage = &coverage;
    }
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
  // An interrupted tour keeps its scratch frames: --resume continues the video from them.
  if (options_.video && !options_.frames && !summary.interrupted) {
    std::error_code ec;
    fs::remove_all(frames_dir_, ec);
  }
  if (video_error) throw *video_error;
}

}  // namespace autotour::tour
