// `expcap probe` end to end, against ffprobe on generated clips and on the real videos.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "capture_test_util.h"
#include "test_support.h"

namespace expcap::capture {
namespace {

using expcap::testing::ExpcapBinary;
using expcap::testing::RunCommand;
using expcap::testing::SharedDataDir;
using expcap::testing::TempDir;
using testing::Ffprobe;
using testing::HaveFfprobe;
using testing::ParseRational;
using testing::PatternFrames;
using testing::WriteClip;

std::string Quote(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

// The expcap program (EXPCAP_BIN, else the one in this build tree).
std::filesystem::path Expcap() { return ExpcapBinary(); }

nlohmann::json ProbeJson(const std::filesystem::path& video, bool count) {
  const auto r = RunCommand(Expcap().string() + " --quiet probe --json " +
                            (count ? "--count " : "") + Quote(video));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << "stderr not clean: " << r.err;
  return nlohmann::json::parse(r.out);
}

// expcap probe and ffprobe describe the same video.
void ExpectAgreesWithFfprobe(const std::filesystem::path& video) {
  SCOPED_TRACE(video.string());
  const auto ours = ProbeJson(video, /*count=*/true);
  const auto theirs = Ffprobe(video, /*count_frames=*/false);
  const auto& stream = theirs.at("streams").at(0);
  // ffprobe gives the stored size; ours is the upright one after a quarter-turn autorotation.
  const int turned = ours.at("autorotation").get<int>();
  const bool swap = turned == 90 || turned == 270;
  EXPECT_EQ(ours.at(swap ? "height" : "width").get<int>(), stream.at("width").get<int>());
  EXPECT_EQ(ours.at(swap ? "width" : "height").get<int>(), stream.at("height").get<int>());
  EXPECT_EQ(ours.at("codec").get<std::string>(), stream.at("codec_name").get<std::string>());
  EXPECT_EQ(ours.at("pixel_format").get<std::string>(), stream.at("pix_fmt").get<std::string>());
  const double fps = ParseRational(stream.at("avg_frame_rate").get<std::string>());
  EXPECT_NEAR(ours.at("fps").get<double>(), fps, 1e-3);
  const double their_duration = std::stod(
      stream.contains("duration") ? stream.at("duration").get<std::string>()
                                  : theirs.at("format").at("duration").get<std::string>());
  EXPECT_NEAR(ours.at("duration").get<double>(), their_duration, 1.0 / fps);
  const int64_t decoded = ours.at("decoded_frames").get<int64_t>();
  if (stream.contains("nb_frames")) {
    const int64_t nb_frames = std::stoll(stream.at("nb_frames").get<std::string>());
    EXPECT_EQ(ours.at("frame_count").get<int64_t>(), nb_frames);
    EXPECT_EQ(decoded, nb_frames);
  }
  EXPECT_EQ(ours.at("corrupt_packets").get<int64_t>(), 0);
  double their_rotation = 0.0;
  if (stream.contains("side_data_list")) {
    for (const auto& side_data : stream.at("side_data_list")) {
      if (side_data.contains("rotation")) their_rotation = side_data.at("rotation").get<double>();
    }
  }
  EXPECT_NEAR(ours.at("rotation").get<double>(), their_rotation, 1e-6);
  // Timestamps span the clip: the last one is one frame short of the duration.
  EXPECT_NEAR(ours.at("first_timestamp").get<double>(), 0.0, 0.5 / fps);
  EXPECT_NEAR(ours.at("last_timestamp").get<double>(), (decoded - 1) / fps, 0.5 / fps);
}

class ProbeCli : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(std::filesystem::exists(Expcap())) << Expcap() << " not built";
    if (!HaveFfprobe()) GTEST_SKIP() << "ffprobe not installed";
  }
};

TEST_F(ProbeCli, AgreesWithFfprobeOnGeneratedClips) {
  TempDir dir;
  const auto frames = PatternFrames(176, 144, 45);
  WriteClip(dir / "a.mp4", frames);
  VideoWriterOptions options;
  options.codec = "mpeg4";
  options.fps = 30;
  WriteClip(dir / "b.avi", frames, options);
  options.codec = "libx264";
  options.fps = 30000.0 / 1001.0;
  WriteClip(dir / "c.mkv", frames, options);
  // Display-matrix rotation (phone videos), set by remuxing with the ffmpeg program.
  const auto r = RunCommand("ffmpeg -v error -i " + Quote(dir / "a.mp4") +
                            " -c copy -metadata:s:v:0 rotate=90 " + Quote(dir / "rotated.mp4"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* name : {"a.mp4", "b.avi", "c.mkv", "rotated.mp4"}) {
    ExpectAgreesWithFfprobe(dir / name);
  }
  EXPECT_NEAR(ProbeJson(dir / "rotated.mp4", false).at("rotation").get<double>(), 90.0, 1e-6);
  const auto mkv = ProbeJson(dir / "c.mkv", true);
  EXPECT_EQ(mkv.at("decoded_frames").get<int>(), 45);
}

TEST_F(ProbeCli, AgreesWithFfprobeOnRealVideos) {
  EXPCAP_REQUIRE_SHARED_DATA("videos");
  int checked = 0;
  std::vector<std::filesystem::path> videos;
  for (const auto& entry : std::filesystem::directory_iterator(SharedDataDir() / "videos")) {
    if (entry.is_regular_file()) videos.push_back(entry.path());
  }
  std::sort(videos.begin(), videos.end());
  for (const auto& video : videos) {
    ExpectAgreesWithFfprobe(video);
    ++checked;
  }
  EXPECT_GT(checked, 0);
}

TEST_F(ProbeCli, HumanReadableByDefault) {
  TempDir dir;
  WriteClip(dir / "h.mp4", PatternFrames(64, 48, 5));
  const auto r = RunCommand(Expcap().string() + " -q probe " + Quote(dir / "h.mp4"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("width:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("64"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("h264"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("decoded_frames"), std::string::npos) << "decoded without --count";
}

TEST_F(ProbeCli, ImageFolder) {
  TempDir dir;
  for (int i = 0; i < 3; ++i) {
    cv::imwrite((dir / ("img_" + std::to_string(i) + ".png")).string(),
                testing::PatternFrame(50, 40, i));
  }
  const auto out = ProbeJson(dir.path(), true);
  EXPECT_EQ(out.at("codec").get<std::string>(), "image");
  EXPECT_EQ(out.at("width").get<int>(), 50);
  EXPECT_EQ(out.at("frame_count").get<int>(), 3);
  EXPECT_EQ(out.at("decoded_frames").get<int>(), 3);
}

// Failures: non-zero exit, one line on stderr naming the file, nothing on stdout.
TEST_F(ProbeCli, BadInputGivesOneLineError) {
  TempDir dir;
  std::ofstream(dir / "text.mp4") << "hello, not a video";
  std::ofstream(dir / "empty.mkv").close();
  WriteClip(dir / "cut.mp4", PatternFrames(64, 48, 20));
  std::filesystem::resize_file(dir / "cut.mp4", std::filesystem::file_size(dir / "cut.mp4") / 2);
  for (const char* name : {"missing.mp4", "text.mp4", "empty.mkv", "cut.mp4"}) {
    const auto r = RunCommand(Expcap().string() + " probe --count " + Quote(dir / name));
    EXPECT_NE(r.exit_code, 0) << name;
    EXPECT_TRUE(r.out.empty()) << name << ": " << r.out;
    EXPECT_NE(r.err.find(name), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("error"), std::string::npos) << r.err;
    // main() prints a leading newline (to end a progress line) and the error line.
    std::string text = r.err;
    while (!text.empty() && text.front() == '\n') text.erase(text.begin());
    while (!text.empty() && text.back() == '\n') text.pop_back();
    EXPECT_EQ(text.find('\n'), std::string::npos) << "more than one line: " << r.err;
  }
  const auto r = RunCommand(Expcap().string() + " probe");
  EXPECT_NE(r.exit_code, 0);
}

}  // namespace
}  // namespace expcap::capture
