// Animation frames to a video, a GIF or a folder of PNGs.
#include "expcap/animation/frame_output.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "expcap/base/error.h"
#include "expcap/capture/video_reader.h"
#include "test_support.h"

namespace expcap::animation {
namespace {

using expcap::testing::TempDir;

cv::Mat Frame(int k) {
  cv::Mat f(96, 128, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::circle(f, {20 + 8 * k, 48}, 12, cv::Scalar(0, 0, 0), 3);
  return f;
}

TEST(FrameOutput, KindFromTheName) {
  TempDir dir;
  EXPECT_EQ(FrameOutputKindOf(dir / "a.MP4"), FrameOutputKind::kVideo);
  EXPECT_EQ(FrameOutputKindOf(dir / "a.gif"), FrameOutputKind::kVideo);
  EXPECT_EQ(FrameOutputKindOf(dir.path()), FrameOutputKind::kFolder);
  EXPECT_EQ(FrameOutputKindOf((dir / "new").string() + "/"), FrameOutputKind::kFolder);
  EXPECT_THROW(FrameOutputKindOf(dir / "a.png"), Error);
  EXPECT_THROW(FrameOutputKindOf(dir / "frames"), Error);  // neither a folder nor a video
}

TEST(FrameOutput, VideoAndGifHoldEveryFrame) {
  for (const char* name : {"a.mp4", "a.gif"}) {
    TempDir dir;
    int calls = 0;
    WriteFrames(Frame, 9, 12.5, dir / name, [&](int64_t done, int64_t total) {
      EXPECT_EQ(total, 9);
      EXPECT_EQ(done, ++calls);
    });
    EXPECT_EQ(calls, 9);
    auto reader = capture::VideoReader::Open(dir / name);
    capture::Frame f;
    int n = 0;
    while (reader->Read(&f)) ++n;
    EXPECT_EQ(n, 9) << name;
  }
}

TEST(FrameOutput, FolderGetsNumberedPngsAndLosesStaleOnes) {
  TempDir dir;
  const auto out = dir / "frames";
  WriteFrames(Frame, 6, 25, out.string() + "/");
  WriteFrames(Frame, 4, 25, out);  // an existing folder: no trailing separator needed
  std::ofstream(out / "notes.txt") << "kept";
  int pngs = 0;
  for (const auto& e : std::filesystem::directory_iterator(out)) pngs += e.path().extension() == ".png";
  EXPECT_EQ(pngs, 4);
  EXPECT_TRUE(std::filesystem::exists(out / "notes.txt"));
  const cv::Mat first = cv::imread((out / FrameFileName(0)).string());
  EXPECT_EQ(cv::norm(first, Frame(0), cv::NORM_INF), 0.0);  // PNG is lossless
  EXPECT_EQ(FrameFileName(0), "frame_00001.png");
}

TEST(FrameOutput, AFailedVideoLeavesTheEarlierOne) {
  TempDir dir;
  const auto path = dir / "a.mp4";
  WriteFrames(Frame, 3, 25, path);
  const auto size = std::filesystem::file_size(path);
  EXPECT_THROW(WriteFrames([](int k) -> cv::Mat {
                 if (k == 2) throw Error("renderer failed");
                 return Frame(k);
               }, 5, 25, path),
               Error);
  EXPECT_EQ(std::filesystem::file_size(path), size);
  EXPECT_THROW(WriteFrames(Frame, 0, 25, path), Error);
}

}  // namespace
}  // namespace expcap::animation
