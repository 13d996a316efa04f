// End to end: expcap normalize, segment and plot on a generated track; bad input gives one
// error line and a non-zero exit.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "expcap/landmarks/formats.h"
#include "expcap/normalize/motion.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap::normalize {
namespace {

using expcap::testing::ExpcapBinary;
using expcap::testing::RunCommand;

std::string Bin() { return ExpcapBinary().string(); }

TEST(Cli, NormalizeSegmentPlot) {
  if (ExpcapBinary().empty() || !std::filesystem::exists(ExpcapBinary())) {
    GTEST_SKIP() << "expcap binary not built";
  }
  expcap::testing::TempDir dir;
  samples::ClipOptions o;
  o.frames = 100;
  o.head = {10, 5, 0.05, 2.0};
  const samples::ClipGenerator clip(samples::MakePerson(1, 8), o);
  landmarks::WriteTrackCsv(clip.TruthSequence("smile.mp4"), dir / "t.csv");
  const auto motion_path = dir / "m.json";
  auto r = RunCommand(Bin() + " -q normalize " + (dir / "t.csv").string() + " -o " +
                      motion_path.string() + " --method similarity --neutral auto");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Motion m = ReadMotionJson(motion_path);
  EXPECT_EQ(m.method, Method::kSimilarity);
  EXPECT_EQ(m.neutral_rule, NeutralRule::kAuto);
  EXPECT_EQ(m.source_track_sha256.size(), 64u);
  EXPECT_EQ(m.num_frames(), 100);

  r = RunCommand(Bin() + " segment " + motion_path.string() + " --json --plot " +
                 (dir / "seg.png").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto segments = nlohmann::json::parse(r.out);
  ASSERT_EQ(segments.size(), 1u) << r.out;
  EXPECT_GT(segments[0]["apex_s"].get<double>(), segments[0]["onset_s"].get<double>());
  EXPECT_GT(std::filesystem::file_size(dir / "seg.png"), 1000u);

  r = RunCommand(Bin() + " plot " + motion_path.string() + " -o " + (dir / "p.svg").string() +
                 " --points 47,53 --parts mouth");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream svg(dir / "p.svg");
  const std::string text((std::istreambuf_iterator<char>(svg)), std::istreambuf_iterator<char>());
  // Cairo's SVG sets text as glyph outlines, so the series are found as stroked paths: at least
  // one per selected point and coordinate, plus the legend's glyphs.
  size_t stroked = 0;
  for (size_t pos = 0; (pos = text.find("<path style=\"fill:none;stroke-width:", pos)) != std::string::npos; ++pos) {
    ++stroked;
  }
  EXPECT_GE(stroked, 4u);
  EXPECT_NE(text.find("xlink:href=\"#glyph"), std::string::npos);
  EXPECT_NE(text.find("</svg>"), std::string::npos);
}

TEST(Cli, BadInputIsOneErrorLine) {
  if (ExpcapBinary().empty() || !std::filesystem::exists(ExpcapBinary())) {
    GTEST_SKIP() << "expcap binary not built";
  }
  expcap::testing::TempDir dir;
  std::ofstream(dir / "bad.csv") << "frame,timestamp\n1,2\n";
  auto r = RunCommand(Bin() + " -q normalize " + (dir / "bad.csv").string() + " -o " +
                      (dir / "m.json").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("error"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir / "m.json"));
  r = RunCommand(Bin() + " -q normalize " + (dir / "missing.csv").string() + " -o " +
                 (dir / "m.json").string());
  EXPECT_NE(r.exit_code, 0);
  std::ofstream(dir / "x.json") << R"({"format":"something"})";
  r = RunCommand(Bin() + " plot " + (dir / "x.json").string() + " -o " + (dir / "p.png").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("neither a motion file"), std::string::npos) << r.err;
  r = RunCommand(Bin() + " normalize " + (dir / "bad.csv").string() + " -o " +
                 (dir / "m.json").string() + " --method magic");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("magic"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace expcap::normalize
