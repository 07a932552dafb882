#include "autotour/tour/frame_writer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "autotour/core/error.h"
#include "autotour/io/image_io.h"
#include "tests/test_utils.h"

namespace autotour::tour {
namespace {

namespace fs = std::filesystem;

std::vector<std::uint8_t> Image(int w, int h, int seed) {
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * h * 3);
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<std::uint8_t>(i * 7 + seed);
  return rgb;
}

TEST(FrameWriter, WritesEveryQueuedFrameInTheBackground) {
  const std::string dir = autotour::testing::MakeTempDir();
  constexpr int kFrames = 30;
  {
    FrameWriter writer(/*capacity=*/3);  // Push has to wait for the thread
    for (int k = 0; k < kFrames; ++k)
      writer.Push(dir + "/" + std::to_string(k) + ".png", 16, 8, Image(16, 8, k));
    writer.Flush();
    EXPECT_EQ(writer.written(), kFrames);
  }
  for (int k = 0; k < kFrames; ++k) {
    const io::PngImage png = io::ReadPng(dir + "/" + std::to_string(k) + ".png");
    EXPECT_EQ(png.pixels, Image(16, 8, k)) << k;
  }
}

TEST(FrameWriter, DestructorDrainsTheQueue) {
  const std::string dir = autotour::testing::MakeTempDir();
  {
    FrameWriter writer;
    for (int k = 0; k < 5; ++k)
      writer.Push(dir + "/" + std::to_string(k) + ".png", 8, 8, Image(8, 8, k));
  }
  for (int k = 0; k < 5; ++k) EXPECT_TRUE(fs::exists(dir + "/" + std::to_string(k) + ".png")) << k;
}

TEST(FrameWriter, AWriteErrorIsReportedOnce) {
  const std::string dir = autotour::testing::MakeTempDir();
  FrameWriter writer;
  writer.Push(dir + "/missing/0.png", 8, 8, Image(8, 8, 0));
  EXPECT_THROW(writer.Flush(), InputError);
  writer.Push(dir + "/1.png", 8, 8, Image(8, 8, 1));  // the error was reported: go on
  writer.Flush();
  EXPECT_EQ(writer.written(), 1);
}

}  // namespace
}  // namespace autotour::tour
