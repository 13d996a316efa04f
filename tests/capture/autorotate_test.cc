// Autorotation: clips stored sideways with a display-matrix rotation (as phones record them) are
// delivered upright, as ffmpeg itself turns them (ffmpeg decoding the same file is the judge), and
// as stored with autorotate = false. The rotation metadata is set by ffmpeg's muxer on a copy of a
// clip of our writer (`-metadata:s:v rotate=R -c copy`, what ffmpeg 5.1 on Debian 12 supports).
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "capture_test_util.h"
#include "expcap/base/error.h"
#include "expcap/capture/image_folder_source.h"
#include "expcap/capture/video_reader.h"
#include "test_support.h"

namespace expcap::capture {
namespace {

namespace fs = std::filesystem;
using expcap::testing::RunCommand;
using expcap::testing::TempDir;

// A landscape frame whose orientation is unambiguous: a red block in the top-left corner, a
// green bar along the bottom edge, and a smooth gradient elsewhere (compresses cleanly).
cv::Mat OrientedFrame(int width, int height) {
  cv::Mat bgr(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(60 + 120 * x / width), 90,
                                          static_cast<uchar>(60 + 100 * y / height));
    }
  }
  cv::rectangle(bgr, cv::Rect(0, 0, width / 4, height / 3), cv::Scalar(30, 30, 230), cv::FILLED);
  cv::rectangle(bgr, cv::Rect(0, height - height / 6, width, height / 6), cv::Scalar(40, 220, 40),
                cv::FILLED);
  // Soft edges: 4:2:0 chroma subsampling then costs little, and the PSNR measures orientation.
  cv::GaussianBlur(bgr, bgr, cv::Size(7, 7), 2.0);
  return bgr;
}

// Rotates `stored` counter-clockwise by a multiple of 90 degrees: the display matrix's meaning
// (libavutil/display.h: av_display_rotation_get is the counter-clockwise angle).
cv::Mat RotateCounterClockwise(const cv::Mat& stored, int ccw_deg) {
  const int d = ((ccw_deg % 360) + 360) % 360;
  cv::Mat out;
  if (d == 0) return stored.clone();
  cv::rotate(stored, out,
             d == 90    ? cv::ROTATE_90_COUNTERCLOCKWISE
             : d == 180 ? cv::ROTATE_180
                        : cv::ROTATE_90_CLOCKWISE);
  return out;
}

// PSNR of the right orientation (codec and YUV conversion noise only) and of a wrong one.
constexpr double kSameDb = 32.0, kDifferentDb = 20.0;

bool HaveFfmpeg() { return RunCommand("ffmpeg -version").exit_code == 0; }

class Autorotate : public ::testing::TestWithParam<int> {
 protected:
  void SetUp() override {
    if (!HaveFfmpeg()) GTEST_SKIP() << "ffmpeg not installed";
    stored_ = OrientedFrame(96, 64);
    testing::WriteClip(dir_ / "plain.mp4", std::vector<cv::Mat>(5, stored_));
    clip_ = dir_ / ("rot" + std::to_string(GetParam()) + ".mp4");
    const auto r = RunCommand("ffmpeg -loglevel error -y -i '" + (dir_ / "plain.mp4").string() +
                              "' -c copy -metadata:s:v rotate=" + std::to_string(GetParam()) +
                              " '" + clip_.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  TempDir dir_;
  cv::Mat stored_;
  fs::path clip_;
};

TEST_P(Autorotate, FramesUprightAsFfmpegTurnsThem) {
  auto reader = VideoReader::Open(clip_);
  const SourceInfo& info = reader->info();
  // The stored rotation is reported as ffprobe reports it.
  const auto probe = testing::Ffprobe(clip_, false);
  double their_rotation = 0;
  for (const auto& sd : probe.at("streams").at(0).value("side_data_list", nlohmann::json::array()))
    if (sd.contains("rotation")) their_rotation = sd.at("rotation").get<double>();
  ASSERT_NE(their_rotation, 0.0) << "the muxer did not store a rotation";
  EXPECT_DOUBLE_EQ(info.rotation_deg, their_rotation);
  const int ccw = static_cast<int>(their_rotation);
  EXPECT_EQ(info.applied_rotation_deg, ((-ccw % 360) + 360) % 360);
  EXPECT_FALSE(info.applied_mirror);

  Frame frame;
  ASSERT_TRUE(reader->Read(&frame));
  const bool quarter = (GetParam() % 180) != 0;
  EXPECT_EQ(frame.bgr.cols, quarter ? 64 : 96);
  EXPECT_EQ(frame.bgr.rows, quarter ? 96 : 64);
  EXPECT_EQ(info.width, frame.bgr.cols);
  EXPECT_EQ(info.height, frame.bgr.rows);

  // The truth: the stored frame turned by the matrix's counter-clockwise angle.
  const cv::Mat upright = RotateCounterClockwise(stored_, ccw);
  EXPECT_GT(testing::Psnr(upright, frame.bgr), kSameDb);
  // Every other orientation is far from it (the content tells orientations apart).
  for (int wrong : {90, 180, 270}) {
    const cv::Mat other = RotateCounterClockwise(stored_, ccw + wrong);
    if (other.size() == frame.bgr.size()) {
      EXPECT_LT(testing::Psnr(other, frame.bgr), kDifferentDb) << wrong;
    }
  }
  // ffmpeg's own autorotated decoding of the file gives the same frame.
  const fs::path png = dir_ / "ffmpeg.png";
  const auto r = RunCommand("ffmpeg -loglevel error -y -i '" + clip_.string() +
                            "' -frames:v 1 '" + png.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat theirs = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_EQ(theirs.size(), frame.bgr.size());
  EXPECT_GT(testing::Psnr(theirs, frame.bgr), kSameDb);
}

TEST_P(Autorotate, OptOutGivesStoredFrames) {
  VideoReaderOptions options;
  options.autorotate = false;
  auto reader = OpenFrameSource(clip_, options);
  EXPECT_NE(reader->info().rotation_deg, 0.0);  // still reported
  EXPECT_EQ(reader->info().applied_rotation_deg, 0);
  EXPECT_EQ(reader->info().width, 96);
  Frame frame;
  ASSERT_TRUE(reader->Read(&frame));
  ASSERT_EQ(frame.bgr.size(), stored_.size());
  EXPECT_GT(testing::Psnr(stored_, frame.bgr), kSameDb);
}

TEST_P(Autorotate, SeekDeliversUprightFramesToo) {
  auto reader = VideoReader::Open(clip_);
  reader->SeekTo(2.0 / 25.0);
  Frame frame;
  ASSERT_TRUE(reader->Read(&frame));
  EXPECT_EQ(frame.bgr.cols, reader->info().width);
  EXPECT_EQ(frame.bgr.rows, reader->info().height);
}

INSTANTIATE_TEST_SUITE_P(Degrees, Autorotate, ::testing::Values(90, 180, 270));

TEST(AutorotateUnrotated, NoMetadataNothingApplied) {
  TempDir dir;
  const cv::Mat stored = OrientedFrame(96, 64);
  testing::WriteClip(dir / "plain.mp4", std::vector<cv::Mat>(3, stored));
  auto reader = VideoReader::Open(dir / "plain.mp4");
  EXPECT_EQ(reader->info().rotation_deg, 0.0);
  EXPECT_EQ(reader->info().applied_rotation_deg, 0);
  Frame frame;
  ASSERT_TRUE(reader->Read(&frame));
  EXPECT_GT(testing::Psnr(stored, frame.bgr), kSameDb);
}

}  // namespace
}  // namespace expcap::capture
