// `expcap compare` end to end: tracks with errors known by construction, in every file format,
// text and JSON output, the plot, and one-line errors for bad input.
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "expcap/landmarks/formats.h"
#include "test_support.h"

namespace expcap {
namespace {

using ::testing::HasSubstr;
using landmarks::FrameRecord;
using landmarks::kNumPoints;
using landmarks::Shape;
using landmarks::ShapeSequence;
using testing::CommandResult;
using testing::ExpcapBinary;
using testing::RunCommand;
using testing::TempDir;

// Reference face with IOD exactly 80 px.
Shape Face() {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(100, 300);
  Shape s;
  for (int i = 0; i < kNumPoints; ++i) s[i] = {u(rng), u(rng)};
  s[landmarks::kOuterEyeCornerLeft] = {160, 150};
  s[landmarks::kOuterEyeCornerRight] = {240, 150};
  return s;
}

Shape Shift(const Shape& s, double dx) {
  Shape out = s;
  for (int i = 0; i < kNumPoints; ++i) out[i].x() += dx;
  return out;
}

// 40 frames at 25 fps. Track: frame k shifted by 0.2 k px (error k * 0.25 % of IOD) except
// frames 30..34, shifted 12 px (15 %); frames 5 and 6 lost; frame 39 missing.
void WriteFixtures(const TempDir& dir, const std::string& track_name) {
  ShapeSequence reference, track;
  for (int k = 0; k < 40; ++k) {
    FrameRecord f;
    f.frame_index = k;
    f.timestamp_s = k / 25.0;
    f.success = true;
    f.confidence = 1.0;
    f.shape = Face();
    reference.frames.push_back(f);
    if (k == 39) continue;
    f.shape = Shift(Face(), (k >= 30 && k < 35) ? 12.0 : 0.2 * k);
    if (k == 5 || k == 6) {
      f.success = false;
      f.confidence = 0.0;
      f.shape = Shape();
    }
    track.frames.push_back(f);
  }
  landmarks::WriteAnyPoints(reference, dir / "reference.csv");
  landmarks::WriteAnyPoints(track, dir / track_name);
}

// The expcap program: EXPCAP_BIN when set, else the path CMake compiled in.
std::string Bin() {
  const auto from_env = ExpcapBinary();
  return "'" + (from_env.empty() ? std::string(EXPCAP_TEST_BINARY) : from_env.string()) + "'";
}

TEST(CompareCli, JsonReportsTheKnownErrors) {
  TempDir dir;
  WriteFixtures(dir, "track.json");
  const CommandResult r = RunCommand(Bin() + " compare " + (dir / "track.json").string() + " " +
                                     (dir / "reference.csv").string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames_evaluated"], 40);
  EXPECT_EQ(j["frames_compared"], 37);
  EXPECT_EQ(j["track_failures"], 3);
  EXPECT_EQ(j["track_missing"], 1);
  EXPECT_EQ(j["failed_frames"], nlohmann::json({5, 6, 39}));
  EXPECT_NEAR(j["worst"].get<double>(), 0.15, 1e-12);
  EXPECT_GE(j["worst_frame"].get<int>(), 30);
  EXPECT_LE(j["worst_frame"].get<int>(), 34);
  // Mean over the 37 compared frames: (sum of 0.2k/80 over k in 0..29 without 5, 6) + 5 * 0.15.
  double sum = 0;
  for (int k = 0; k < 30; ++k) {
    if (k != 5 && k != 6) sum += 0.2 * k / 80.0;
  }
  sum += 5 * 0.15 + (0.2 * 35 + 0.2 * 36 + 0.2 * 37 + 0.2 * 38) / 80.0;
  EXPECT_NEAR(j["mean"].get<double>(), sum / 37.0, 1e-12);
  // Over 10 %: frames 30..34 and the 3 failures, of 40.
  EXPECT_NEAR(j["fraction_over_threshold"].get<double>(), 8.0 / 40.0, 1e-12);
  EXPECT_NEAR(j["per_part_mean"]["mouth"].get<double>(), sum / 37.0, 1e-12);
  ASSERT_EQ(j["frames"].size(), 40u);
  EXPECT_TRUE(j["frames"][5]["nme"].is_null());
  EXPECT_TRUE(j["frames"][5]["failed"].get<bool>());
  EXPECT_NEAR(j["frames"][10]["nme"].get<double>(), 2.0 / 80.0, 1e-12);
}

TEST(CompareCli, TextReportAndPlot) {
  TempDir dir;
  WriteFixtures(dir, "track.csv");
  const auto plot = dir / "error.png";
  const CommandResult r = RunCommand(Bin() + " compare " + (dir / "track.csv").string() + " " +
                                     (dir / "reference.csv").string() + " --plot " + plot.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("frames compared            37 of 40"));
  EXPECT_THAT(r.out, HasSubstr("track failures             3 (success=0: 2, missing: 1)"));
  EXPECT_THAT(r.out, HasSubstr("failed frames              5-6, 39"));
  EXPECT_THAT(r.out, HasSubstr("worst frame                frame 3"));
  EXPECT_THAT(r.out, HasSubstr("15.00 %"));
  EXPECT_THAT(r.out, HasSubstr("frames over 10.00 %        20.00 %"));
  EXPECT_THAT(r.out, HasSubstr("eye_left"));
  const cv::Mat img = cv::imread(plot.string());
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1100);
  EXPECT_GT(img.rows, 600);  // two panels: error (with failures shaded), per part
  // Not blank: a good share of non-white pixels, but mostly white background.
  cv::Mat gray;
  cv::cvtColor(img, gray, cv::COLOR_BGR2GRAY);
  const double non_white = static_cast<double>(cv::countNonZero(gray < 250)) / gray.total();
  EXPECT_GT(non_white, 0.02);
  EXPECT_LT(non_white, 0.5);

  const auto svg = dir / "error.svg";
  ASSERT_EQ(RunCommand(Bin() + " compare " + (dir / "track.csv").string() + " " +
                       (dir / "reference.csv").string() + " --plot " + svg.string())
                .exit_code,
            0);
  std::ifstream in(svg);
  std::stringstream ss;
  ss << in.rdbuf();
  // Cairo's SVG: the series as stroked paths, the text as glyph outlines.
  EXPECT_THAT(ss.str(), HasSubstr("<svg xmlns=\"http://www.w3.org/2000/svg\""));
  EXPECT_THAT(ss.str(), HasSubstr("<path style=\"fill:none;stroke-width:"));
  EXPECT_THAT(ss.str(), HasSubstr("xlink:href=\"#glyph"));
  EXPECT_THAT(ss.str(), HasSubstr("</svg>"));
}

TEST(CompareCli, PtsAgainstATrackUsesFrameZero) {
  TempDir dir;
  WriteFixtures(dir, "track.csv");
  landmarks::WritePts(Shift(Face(), 4.0), dir / "face.pts");
  const CommandResult r = RunCommand(Bin() + " compare " + (dir / "face.pts").string() + " " +
                                     (dir / "reference.csv").string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames_compared"], 1);
  EXPECT_EQ(j["track_missing"], 39);
  EXPECT_NEAR(j["mean"].get<double>(), 4.0 / 80.0, 1e-12);
}

TEST(CompareCli, BadInputGivesOneLineErrors) {
  TempDir dir;
  WriteFixtures(dir, "track.csv");
  const std::string ref = (dir / "reference.csv").string();
  CommandResult r = RunCommand(Bin() + " compare " + (dir / "nope.csv").string() + " " + ref);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("nope.csv: file not found"));

  {
    std::ofstream bad(dir / "bad.csv");
    bad << "frame,timestamp\n1,2\n";
  }
  r = RunCommand(Bin() + " compare " + (dir / "bad.csv").string() + " " + ref);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("bad.csv:1: header has 2 columns"));
  // The error is a single line (after the progress line break main() prints).
  std::string trimmed = r.err;
  while (!trimmed.empty() && trimmed.front() == '\n') trimmed.erase(0, 1);
  EXPECT_EQ(std::count(trimmed.begin(), trimmed.end(), '\n'), 1) << r.err;

  r = RunCommand(Bin() + " compare " + (dir / "track.csv").string() + " " + ref + " --plot " +
                 (dir / "plot.gif").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("expected a .png, .svg or .pdf"));
  EXPECT_FALSE(std::filesystem::exists(dir / "plot.gif"));

  r = RunCommand(Bin() + " compare " + (dir / "track.csv").string() + " " + ref + " --threshold -3");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("threshold"));

  r = RunCommand(Bin() + " compare " + (dir / "track.csv").string());
  EXPECT_EQ(r.exit_code, 2);  // usage error from the parser
  EXPECT_THAT(r.err, HasSubstr("REFERENCE"));
}

}  // namespace
}  // namespace expcap
