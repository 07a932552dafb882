#include "autotour/tour/video.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>

#include "autotour/core/error.h"
#include "autotour/tour/recorder.h"
#include "autotour/tour/tour_test_utils.h"
#include "tests/test_utils.h"

namespace autotour::tour {
namespace {

namespace fs = std::filesystem;

#define SKIP_WITHOUT_FFMPEG()                                                               \
  do {                                                                                      \
    if (!FindProgram("ffmpeg") || !FindProgram("ffprobe")) {                                \
      GTEST_SKIP() << "SKIPPED LOUDLY: ffmpeg/ffprobe not on PATH (Debian package ffmpeg, " \
                      "scripts/install_deps.sh)";                                           \
    }                                                                                       \
  } while (0)

// Sets an environment variable for the scope.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    const char* old = std::getenv(name);
    if (old != nullptr) old_ = old;
    had_ = old != nullptr;
    ::setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (had_) {
      ::setenv(name_, old_.c_str(), 1);
    } else {
      ::unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::string old_;
  bool had_ = false;
};

TEST(FindProgram, FindsShAndNotNonsense) {
  EXPECT_TRUE(FindProgram("sh").has_value());
  EXPECT_FALSE(FindProgram("autotour-no-such-program-xyz").has_value());
}

TEST(RunProgram, CapturesOutputAndTheLastErrorLine) {
  const ProgramResult r = RunProgram({"sh", "-c", "echo out; echo one >&2; echo two >&2; exit 3"});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(r.output, "out\n");
  EXPECT_EQ(r.error_tail, "two");
}

TEST(Video, RecorderEncodesOneVideoFramePerStep) {
  SKIP_WITHOUT_FFMPEG();
  const std::string dir = autotour::testing::MakeTempDir() + "/tour";
  RecordingOptions options;
  options.video = true;  // frames off: they go to a scratch folder that is removed
  constexpr int kSteps = 12;
  {
    RunInfo info;
    info.planned_steps = kSteps;
    TourRecorder recorder(dir, false, options, info);
    // Odd sizes: yuv420p needs even ones, the encoder pads.
    for (int k = 0; k < kSteps; ++k)
      recorder.Record(testing::SyntheticRecord(k), testing::SyntheticFrame(k, 65, 49));
    control::ExplorerSummary done;
    done.steps = kSteps;
    done.termination = control::Termination::kSteps;
    recorder.Finish(done);
    EXPECT_EQ(recorder.summary()["files"]["video"], "tour.mp4");
  }
  EXPECT_TRUE(fs::exists(dir + "/tour.mp4"));
  EXPECT_FALSE(fs::exists(dir + "/tour.mp4.tmp"));
  EXPECT_FALSE(fs::exists(dir + "/.frames.tmp"));
  EXPECT_FALSE(fs::exists(dir + "/frames"));
  EXPECT_EQ(CountVideoFrames(dir + "/tour.mp4"), kSteps);
  const ProgramResult probe =
      RunProgram({"ffprobe", "-v", "error", "-select_streams", "v:0", "-show_entries",
                  "stream=codec_name,pix_fmt,width,height", "-of", "csv=p=0", dir + "/tour.mp4"});
  EXPECT_EQ(probe.output, "h264,66,50,yuv420p\n");
}

TEST(Video, MissingFfmpegIsAOneLineErrorBeforeAnythingIsWritten) {
  const std::string dir = autotour::testing::MakeTempDir() + "/tour";
  const ScopedEnv path("PATH", autotour::testing::MakeTempDir());  // an empty PATH directory
  RecordingOptions options;
  options.video = true;
  try {
    TourRecorder recorder(dir, false, options, RunInfo{});
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.message(), ::testing::HasSubstr("ffmpeg not found"));
    EXPECT_EQ(e.where(), "--video");
  }
  EXPECT_FALSE(fs::exists(dir));
}

TEST(Video, EncoderErrorsAreOneLine) {
  SKIP_WITHOUT_FFMPEG();
  const std::string dir = autotour::testing::MakeTempDir();
  try {
    EncodeVideo(dir + "/nothing-here", 0, dir + "/out.mp4", {});
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.message(), ::testing::StartsWith("ffmpeg failed"));
    EXPECT_EQ(e.message().find('\n'), std::string::npos);
  }
  EXPECT_FALSE(fs::exists(dir + "/out.mp4.tmp"));
}

}  // namespace
}  // namespace autotour::tour
