// Writer + reader round trips on generated clips, judged against the frames written and against
// ffprobe (an independent reader).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "capture_test_util.h"
#include "expcap/base/error.h"
#include "expcap/capture/video_reader.h"
#include "expcap/capture/video_writer.h"
#include "test_support.h"

namespace expcap::capture {
namespace {

using expcap::testing::TempDir;
using testing::Ffprobe;
using testing::HaveFfprobe;
using testing::ParseRational;
using testing::PatternFrames;
using testing::Psnr;
using testing::WriteClip;

struct RoundTripCase {
  std::string codec;
  std::string extension;
  double fps;
};

void PrintTo(const RoundTripCase& c, std::ostream* os) {
  *os << c.codec << " in " << c.extension << " at " << c.fps << " fps";
}

class RoundTrip : public ::testing::TestWithParam<RoundTripCase> {};

TEST_P(RoundTrip, SameFramesTimestampsAndQuality) {
  const RoundTripCase& c = GetParam();
  TempDir dir;
  const auto path = dir / ("clip" + c.extension);
  constexpr int kFrames = 40;
  const auto frames = PatternFrames(192, 144, kFrames);
  VideoWriterOptions options;
  options.codec = c.codec;
  options.fps = c.fps;
  EXPECT_EQ(WriteClip(path, frames, options), c.codec);

  auto reader = VideoReader::Open(path);
  EXPECT_EQ(reader->info().width, 192);
  EXPECT_EQ(reader->info().height, 144);
  EXPECT_NEAR(reader->info().fps, c.fps, 1e-3);
  Frame frame;
  int n = 0;
  double min_psnr = 1e9;
  while (reader->Read(&frame)) {
    ASSERT_LT(n, kFrames) << "more frames than written";
    EXPECT_EQ(frame.index, n);
    EXPECT_NEAR(frame.timestamp_s, n / c.fps, 0.5 / c.fps) << "frame " << n;
    ASSERT_EQ(frame.bgr.size(), frames[n].size());
    ASSERT_EQ(frame.bgr.type(), CV_8UC3);
    min_psnr = std::min(min_psnr, Psnr(frames[n], frame.bgr));
    ++n;
  }
  EXPECT_EQ(n, kFrames);
  std::printf("%s%s: min PSNR %.2f dB over %d frames\n", c.codec.c_str(), c.extension.c_str(),
              min_psnr, n);
  EXPECT_GT(min_psnr, 35.0) << c.codec << " at default quality";
  EXPECT_EQ(reader->corrupt_packets(), 0);

  if (!HaveFfprobe()) GTEST_SKIP() << "ffprobe not installed: independent check skipped";
  const auto probe = Ffprobe(path, /*count_frames=*/true);
  const auto& stream = probe.at("streams").at(0);
  EXPECT_EQ(std::stoi(stream.at("nb_read_frames").get<std::string>()), kFrames);
  EXPECT_EQ(stream.at("width").get<int>(), 192);
  EXPECT_NEAR(ParseRational(stream.at("avg_frame_rate").get<std::string>()), c.fps, 1e-3);
  const std::string expected_codec = c.codec == "libx264" ? "h264" : c.codec;
  EXPECT_EQ(stream.at("codec_name").get<std::string>(), expected_codec);
  EXPECT_EQ(reader->info().codec, expected_codec);
}

INSTANTIATE_TEST_SUITE_P(Codecs, RoundTrip,
                         ::testing::Values(RoundTripCase{"libx264", ".mp4", 25.0},
                                           RoundTripCase{"libx264", ".mkv", 30000.0 / 1001.0},
                                           RoundTripCase{"mpeg4", ".avi", 30.0},
                                           RoundTripCase{"ffv1", ".mkv", 24.0},
                                           RoundTripCase{"mjpeg", ".avi", 25.0}),
                         [](const auto& info) {
                           return info.param.codec + "_" + info.param.extension.substr(1);
                         });

// x264's default settings use B-frames and lookahead: the last frames only leave the encoder
// when it is drained, and only leave the decoder when it is drained. Both ends must be flushed.
TEST(VideoIo, LastFramesNotLostWithBFrames) {
  TempDir dir;
  const auto path = dir / "bframes.mp4";
  constexpr int kFrames = 37;  // not a multiple of the GOP or the B-frame group
  const auto frames = PatternFrames(128, 96, kFrames);
  VideoWriterOptions options;
  options.preset = "medium";  // 3 B-frames, b-pyramid
  WriteClip(path, frames, options);
  if (HaveFfprobe()) {
    const auto probe = Ffprobe(path, false);
    EXPECT_GT(probe.at("streams").at(0).at("has_b_frames").get<int>(), 0) << "clip has no B-frames";
  }
  auto reader = VideoReader::Open(path);
  std::vector<Frame> got;
  Frame frame;
  while (reader->Read(&frame)) got.push_back(frame);
  ASSERT_EQ(static_cast<int>(got.size()), kFrames);
  // The last frame decoded is the last frame written (not its neighbour).
  EXPECT_GT(Psnr(frames[kFrames - 1], got.back().bgr), 35.0);
  EXPECT_GT(Psnr(frames[kFrames - 1], got.back().bgr),
            Psnr(frames[kFrames - 2], got.back().bgr) + 3);
  // Presentation order: timestamps strictly increasing.
  for (size_t i = 1; i < got.size(); ++i) EXPECT_GT(got[i].timestamp_s, got[i - 1].timestamp_s);
}

TEST(VideoIo, SeekLandsOnTheRightFrame) {
  TempDir dir;
  const auto path = dir / "seek.mp4";
  constexpr int kFrames = 90;
  constexpr double kFps = 25.0;  // key frames every 50 frames: most seeks decode from a key frame
  WriteClip(path, PatternFrames(160, 120, kFrames));
  std::vector<Frame> sequential;
  {
    auto reader = VideoReader::Open(path);
    Frame frame;
    while (reader->Read(&frame)) sequential.push_back(frame);
  }
  ASSERT_EQ(static_cast<int>(sequential.size()), kFrames);

  auto reader = VideoReader::Open(path);
  // (time asked, frame expected): exact frame times, between frames (next one), backwards, start.
  const std::vector<std::pair<double, int>> cases = {{2.0, 50}, {1.0, 25},  {0.5, 13},  {3.0, 75},
                                                     {0.0, 0},  {2.21, 56}, {1.96, 49}, {3.56, 89}};
  for (const auto& [t, expected] : cases) {
    reader->SeekTo(t);
    Frame frame;
    ASSERT_TRUE(reader->Read(&frame)) << "seek to " << t;
    EXPECT_EQ(frame.index, expected) << "seek to " << t;
    EXPECT_NEAR(frame.timestamp_s, expected / kFps, 1e-6) << "seek to " << t;
    EXPECT_EQ(cv::norm(frame.bgr, sequential[expected].bgr, cv::NORM_INF), 0.0)
        << "seek to " << t << " decoded a different picture than sequential reading";
    // Reading on continues with the following frame.
    if (expected + 1 < kFrames) {
      ASSERT_TRUE(reader->Read(&frame));
      EXPECT_EQ(frame.index, expected + 1);
      EXPECT_EQ(cv::norm(frame.bgr, sequential[expected + 1].bgr, cv::NORM_INF), 0.0);
    }
  }
  reader->SeekTo(10.0);  // past the end
  Frame frame;
  EXPECT_FALSE(reader->Read(&frame));
  EXPECT_THROW(reader->SeekTo(std::nan("")), Error);
}

// yuv420p needs even sizes: odd ones are padded by repeating the last column/row.
TEST(VideoIo, OddSizesArePaddedNotCropped) {
  for (const std::string codec : {"libx264", "mpeg4"}) {
    TempDir dir;
    const auto path = dir / (codec == "libx264" ? "odd.mp4" : "odd.avi");
    const auto frames = PatternFrames(161, 121, 10);
    VideoWriterOptions options;
    options.codec = codec;
    WriteClip(path, frames, options);
    auto reader = VideoReader::Open(path);
    EXPECT_EQ(reader->info().width, 162) << codec;
    EXPECT_EQ(reader->info().height, 122) << codec;
    Frame frame;
    int n = 0;
    while (reader->Read(&frame)) {
      const cv::Rect original(0, 0, 161, 121);
      EXPECT_GT(Psnr(frames[n], frame.bgr(original)), 35.0) << codec << " frame " << n;
      // The padding column repeats the last one (up to coding error).
      const cv::Mat last_col = frame.bgr.col(160), pad_col = frame.bgr.col(161);
      EXPECT_GT(Psnr(last_col, pad_col), 30.0) << codec;
      ++n;
    }
    EXPECT_EQ(n, 10) << codec;
  }
}

// .gif: the default codec becomes FFmpeg's gif encoder (a fixed 256-colour palette): every frame
// is in the file at its rate, and a drawing's flat colours survive the palette.
TEST(VideoIo, GifHoldsEveryFrameOfADrawing) {
  TempDir dir;
  const auto path = dir / "drawing.gif";
  std::vector<cv::Mat> frames;
  for (int k = 0; k < 12; ++k) {
    cv::Mat f(120, 160, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::circle(f, {40 + 6 * k, 60}, 20, cv::Scalar(0, 0, 0), 3);
    cv::rectangle(f, {100, 20}, {140, 50}, cv::Scalar(0, 0, 255), cv::FILLED);
    frames.push_back(f);
  }
  VideoWriterOptions options;
  options.fps = 20;
  EXPECT_EQ(WriteClip(path, frames, options), "gif");
  auto reader = VideoReader::Open(path);
  EXPECT_EQ(reader->info().codec, "gif");
  EXPECT_EQ(reader->info().width, 160);
  Frame frame;
  int n = 0;
  while (reader->Read(&frame)) {
    ASSERT_LT(n, 12);
    EXPECT_NEAR(frame.timestamp_s, n / 20.0, 0.011) << n;
    EXPECT_GT(Psnr(frames[static_cast<size_t>(n)], frame.bgr), 25.0) << n;
    ++n;
  }
  EXPECT_EQ(n, 12);
}

TEST(VideoIo, FrameSizeFromTheFirstFrame) {
  TempDir dir;
  const auto path = dir / "lazy.mkv";
  const auto frames = PatternFrames(96, 64, 5);
  auto writer = VideoWriter::Open(path, 0, 0);
  for (const auto& f : frames) writer->Write(f);
  writer->Close();
  EXPECT_EQ(writer->frames_written(), 5);
  auto reader = VideoReader::Open(path);
  EXPECT_EQ(reader->info().width, 96);
  EXPECT_EQ(reader->info().height, 64);
}

TEST(VideoIo, WriterRejectsBadFramesAndOptionsClearly) {
  TempDir dir;
  const auto path = dir / "bad.mp4";
  auto writer = VideoWriter::Open(path, 64, 48);
  try {
    writer->Write(cv::Mat(40, 64, CV_8UC3, cv::Scalar::all(0)));
    FAIL() << "wrong size accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.mp4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("64x40"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(path));

  auto gray_writer = VideoWriter::Open(dir / "gray.mp4", 64, 48);
  EXPECT_THROW(gray_writer->Write(cv::Mat(48, 64, CV_8UC1, cv::Scalar::all(0))), Error);

  VideoWriterOptions options;
  options.codec = "no_such_codec";
  try {
    VideoWriter::Open(dir / "x.mp4", 64, 48, options);
    FAIL() << "unknown codec accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_codec"), std::string::npos) << e.what();
  }
  EXPECT_THROW(VideoWriter::Open(dir / "x.unknownext", 64, 48), Error);
  options = {};
  options.codec = "ffv1";  // MP4 cannot carry FFV1
  EXPECT_THROW(VideoWriter::Open(dir / "ffv1.mp4", 64, 48, options), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "ffv1.mp4"));
  options = {};
  options.fps = 0;
  EXPECT_THROW(VideoWriter::Open(dir / "x.mp4", 64, 48, options), Error);
  options = {};
  options.crf = 99;
  EXPECT_THROW(VideoWriter::Open(dir / "x.mp4", 64, 48, options), Error);
}

// Output is atomic: a writer abandoned by an exception leaves an earlier file intact and no
// temporary file behind; a closed one replaces it completely.
TEST(VideoIo, WritingIsAtomic) {
  TempDir dir;
  const auto path = dir / "out.mp4";
  const auto old_frames = PatternFrames(64, 48, 3);
  WriteClip(path, old_frames);
  const auto old_size = std::filesystem::file_size(path);
  try {
    auto writer = VideoWriter::Open(path, 64, 48);
    for (const auto& f : PatternFrames(64, 48, 20)) writer->Write(f);
    throw std::runtime_error("job failed midway");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(std::filesystem::file_size(path), old_size);
  int entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 1) << "temporary file left behind";
  {
    auto reader = VideoReader::Open(path);
    Frame frame;
    int n = 0;
    while (reader->Read(&frame)) ++n;
    EXPECT_EQ(n, 3);
  }
  WriteClip(path, PatternFrames(64, 48, 8));
  auto reader = VideoReader::Open(path);
  Frame frame;
  int n = 0;
  while (reader->Read(&frame)) ++n;
  EXPECT_EQ(n, 8);
}

}  // namespace
}  // namespace expcap::capture
