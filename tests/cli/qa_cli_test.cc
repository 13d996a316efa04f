// Regression tests for defects found by using expcap as a user would: every failure is exactly one
// line "expcap: error: ..." on stderr, nothing already written is lost when a command fails, and
// the pictures commands draw stay legible (no clipped title, a legend on the retarget overlay).
#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "../library/library_test_util.h"
#include "expcap/landmarks/formats.h"
#include "test_support.h"

namespace expcap {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;
using library::testing::ImageFromFace;
using library::testing::SyntheticTrack;
using samples::Expression;
using testing::CommandResult;
using testing::TempDir;

std::string Bin() {
  const auto from_env = expcap::testing::ExpcapBinary();
  return from_env.empty() ? std::string(EXPCAP_TEST_BINARY) : from_env.string();
}

CommandResult Expcap(const std::string& args) { return testing::RunCommand(Bin() + " -q " + args); }

std::string ReadBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteText(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

// The failure contract: non-zero exit, stderr exactly one line starting "expcap: error: ".
void ExpectOneLineError(const CommandResult& r, const std::string& what) {
  EXPECT_NE(r.exit_code, 0) << what;
  EXPECT_THAT(r.err, StartsWith("expcap: error: ")) << what;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << what << ": " << r.err;
}

TEST(QaCli, FailuresAreOneLineWithoutLeadingBlankLine) {
  TempDir dir;
  // Before: "\nexpcap: error: ..." (a blank line first).
  ExpectOneLineError(Expcap("probe " + (dir / "missing.mp4").string()), "probe missing");
  // Before: dlib's two-line message was printed as is.
  WriteText(dir / "model.dat", "not a dlib model\n");
  const auto r = Expcap("landmarks " + (dir / "face.png").string() + " --csv " +
                        (dir / "out.csv").string() + " --dlib-model " + (dir / "model.dat").string());
  ExpectOneLineError(r, "landmarks bad model");
  EXPECT_THAT(r.err, HasSubstr("model.dat"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out.csv"));
}

// On a terminal, a warning printed while the bar is drawn starts its own line, and so does the
// summary after it (before: both were appended to the bar's line). `script` gives a terminal.
TEST(QaCli, WarningsAndSummaryStartTheirOwnLineOnATerminal) {
  if (testing::RunCommand("script --version").exit_code != 0) GTEST_SKIP() << "no `script` program";
  TempDir dir;
  for (const char* name : {"a.png", "b.png", "c.png", "d.png"}) WriteText(dir / name, "not an image");
  const std::string inner = Bin() + " landmarks " + dir.path().string() + " --csv " +
                            (dir / "out.csv").string() + " --keep-going";
  const auto r = testing::RunCommand("script -qec '" + inner + "' /dev/null");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  std::istringstream lines(r.out);  // script copies the terminal (our stderr) to its stdout
  std::string line;
  int warnings = 0, summaries = 0;
  while (std::getline(lines, line)) {
    line.erase(std::remove(line.begin(), line.end(), '\r'), line.end());
    if (line.find("expcap: warning") != std::string::npos) {
      ++warnings;
      EXPECT_THAT(line, StartsWith("expcap: warning")) << "warning appended to another line";
    }
    if (line.find("images with a face") != std::string::npos) {
      ++summaries;
      EXPECT_THAT(line, StartsWith("landmarks: 0 of 4 images")) << "summary appended to the bar";
    }
  }
  EXPECT_EQ(warnings, 4) << r.out;
  EXPECT_EQ(summaries, 1) << r.out;
}

// Before: "A subcommand is required" for a mistyped subcommand too, with a pointer to the top help.
TEST(QaCli, UnknownSubcommandIsNamedWithTheChoices) {
  auto r = Expcap("frobnicate");
  ExpectOneLineError(r, "expcap frobnicate");
  EXPECT_THAT(r.err, HasSubstr("unknown subcommand 'frobnicate' (probe, compare, synth, library"));
  r = Expcap("library frob");
  ExpectOneLineError(r, "expcap library frob");
  EXPECT_THAT(r.err, HasSubstr("unknown subcommand 'frob' (add, list, show"));
  EXPECT_THAT(r.err, HasSubstr("see expcap library --help"));
  r = Expcap("library");
  ExpectOneLineError(r, "expcap library");
  EXPECT_THAT(r.err, HasSubstr("a subcommand is required (add, list"));
}

TEST(QaCli, UsageNamesTheProgramNotItsPath) {
  const auto r = testing::RunCommand(Bin() + " probe --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_THAT(r.out, HasSubstr("Usage: expcap probe"));
}

TEST(QaCli, CompareThresholdInPercentAndAllFailedTrackStillPlots) {
  TempDir dir;
  const samples::Person p = samples::MakePerson(1, 7);
  landmarks::ShapeSequence ref = SyntheticTrack(p, Expression::kHappiness, 12, ImageFromFace(0, 1, 320, 240));
  landmarks::WriteTrackCsv(ref, dir / "ref.csv");
  landmarks::ShapeSequence lost = ref;
  for (auto& f : lost.frames) {
    f.success = false;
    for (int i = 0; i < landmarks::kNumPoints; ++i) f.shape[i].setConstant(std::nan(""));
  }
  landmarks::WriteTrackCsv(lost, dir / "lost.csv");

  auto r = Expcap("compare " + (dir / "ref.csv").string() + " " + (dir / "ref.csv").string() + " --threshold -1");
  ExpectOneLineError(r, "threshold -1");
  EXPECT_THAT(r.err, HasSubstr("got -1"));  // the value as typed, not -0.010000

  // Before: "no finite data point in any series" although the plot has the failure spans to show.
  const auto png = dir / "lost.png";
  r = Expcap("compare " + (dir / "lost.csv").string() + " " + (dir / "ref.csv").string() + " --plot " +
             png.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("(success=0: 12"));
  const cv::Mat img = cv::imread(png.string());
  ASSERT_FALSE(img.empty());
  // The failure shading (light red) covers the middle of the panel.
  const cv::Vec3b mid = img.at<cv::Vec3b>(img.rows / 2, img.cols / 2);
  EXPECT_GT(mid[2], mid[1] + 15) << "expected the red failure shading in the middle";
}

// One frame against one frame (two .pts files): the per-part panel shows a dot per part (before:
// a series of one point without markers drew nothing, the panel stayed empty).
TEST(QaCli, OneFramePlotShowsThePartErrors) {
  TempDir dir;
  const samples::Person p = samples::MakePerson(2, 9);
  const auto seq = SyntheticTrack(p, Expression::kSurprise, 12, ImageFromFace(0, 1, 320, 240));
  landmarks::WritePts(seq.frames.front().shape, dir / "a.pts");
  landmarks::WritePts(seq.frames.back().shape, dir / "b.pts");
  const auto png = dir / "one.png";
  const auto r = Expcap("compare " + (dir / "a.pts").string() + " " + (dir / "b.pts").string() + " --plot " +
                        png.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat img = cv::imread(png.string());
  ASSERT_FALSE(img.empty());
  // Saturated (series-coloured) pixels in the lower panel, left of the legend.
  int coloured = 0;
  for (int y = img.rows / 2 + 40; y < img.rows - 70; ++y) {
    for (int x = 100; x < img.cols * 3 / 4; ++x) {
      const cv::Vec3b px = img.at<cv::Vec3b>(y, x);
      const int hi = std::max({px[0], px[1], px[2]}), lo = std::min({px[0], px[1], px[2]});
      if (hi - lo > 80) ++coloured;
    }
  }
  EXPECT_GT(coloured, 40) << "the per-part panel is empty";
}

class QaLibraryCli : public ::testing::Test {
 protected:
  void SetUp() override {
    db_ = (dir_ / "lib.sqlite").string();
    for (int id = 1; id <= 2; ++id) {
      const samples::Person p = samples::MakePerson(id, 40 + id);
      const auto track = dir_ / ("p" + std::to_string(id) + ".csv");
      landmarks::WriteTrackCsv(SyntheticTrack(p, Expression::kHappiness, 14, ImageFromFace(2.0 * id, 1.0, 320, 240)),
                               track);
      const auto r = Expcap("library add --db " + db_ + " --expression happiness --person p" +
                            std::to_string(id) + " " + track.string());
      ASSERT_EQ(r.exit_code, 0) << r.err;
    }
    ASSERT_EQ(Expcap("library average --db " + db_ + " --expression happiness --frames 9").exit_code, 0);
    face_ = (dir_ / "p2.csv").string();
  }
  std::string Retarget(const std::string& rest) const {
    return "retarget --db " + db_ + " --expression happiness --face " + face_ + " " + rest;
  }
  TempDir dir_;
  std::string db_, face_;
};

TEST_F(QaLibraryCli, RetargetKeepsAnExistingOutputWhenItFails) {
  const auto out = dir_ / "keep.csv";
  WriteText(out, "precious\n");
  // Before: keep.csv was replaced, then the overlay failed.
  ExpectOneLineError(Expcap(Retarget("-o " + out.string() + " --overlay " + (dir_ / "nodir" / "o.png").string())),
                     "overlay in a missing folder");
  EXPECT_EQ(ReadBytes(out), "precious\n");
  // Before: an unknown extension was written as CSV.
  ExpectOneLineError(Expcap(Retarget("-o " + (dir_ / "out.txt").string())), "-o out.txt");
  EXPECT_FALSE(std::filesystem::exists(dir_ / "out.txt"));
  // Before: --person was silently ignored when --entry was given.
  const auto r = Expcap(Retarget("-o " + (dir_ / "x.csv").string() + " --entry 1 --person p2"));
  ExpectOneLineError(r, "--entry with --person");
  EXPECT_FALSE(std::filesystem::exists(dir_ / "x.csv"));
}

TEST_F(QaLibraryCli, RetargetOverlayShowsBothShapesAndALegend) {
  const auto png = dir_ / "overlay.png";
  const auto r = Expcap(Retarget("-o " + (dir_ / "rt.csv").string() + " --overlay " + png.string()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat img = cv::imread(png.string());
  ASSERT_FALSE(img.empty());
  EXPECT_GE(std::max(img.cols, img.rows), 600);
  int red = 0, blue = 0, legend_dark = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b px = img.at<cv::Vec3b>(y, x);
      if (px[2] > 180 && px[1] < 90 && px[0] < 90) ++red;
      if (px[0] > 120 && px[2] < 80) ++blue;
      if (y < 50 && px[0] + px[1] + px[2] < 600) ++legend_dark;
    }
  }
  // Before: the neutral was drawn in light grey beneath the result and vanished where they met.
  EXPECT_GT(red, 500);
  EXPECT_GT(blue, 300);
  EXPECT_GT(legend_dark, 100) << "expected the legend text at the top";
}

// An output that is one of the command's inputs is refused before anything is written (before:
// `library export -o LIB --db LIB` replaced the library with its JSON export; retarget overwrote
// its --face file; landmarks its input image).
TEST_F(QaLibraryCli, AnOutputThatIsAnInputIsRefusedAndTheInputKept) {
  const std::string db_before = ReadBytes(db_);
  auto r = Expcap("library export --db " + db_ + " -o " + (dir_ / "." / "lib.sqlite").string());
  ExpectOneLineError(r, "export over the library");
  EXPECT_THAT(r.err, HasSubstr("library (--db) itself"));
  EXPECT_EQ(ReadBytes(db_), db_before);
  EXPECT_EQ(Expcap("library list --db " + db_).exit_code, 0);

  const std::string face_before = ReadBytes(face_);
  ExpectOneLineError(Expcap(Retarget("-o " + face_)), "retarget over its face");
  EXPECT_EQ(ReadBytes(face_), face_before);

  const auto image = dir_ / "face.png";
  WriteText(image, "stand-in image bytes");
  ExpectOneLineError(Expcap("landmarks " + image.string() + " --csv " + image.string()), "landmarks over its image");
  EXPECT_EQ(ReadBytes(image), "stand-in image bytes");
}

TEST_F(QaLibraryCli, ReadingCommandsRefuseAnEmptyFileAndLeaveItEmpty) {
  const auto empty = dir_ / "empty.sqlite";
  WriteText(empty, "");
  // Before: `list` turned the 0-byte file into a 64 KB SQLite database.
  const std::vector<std::string> reading = {"library list", "library show --average happiness",
                                            "library export -o " + (dir_ / "e.json").string()};
  for (const std::string& cmd : reading) {
    ExpectOneLineError(Expcap(cmd + " --db " + empty.string()), cmd);
    EXPECT_EQ(std::filesystem::file_size(empty), 0u) << cmd;
  }
  EXPECT_FALSE(std::filesystem::exists(dir_ / "e.json"));
  // Creating commands may still start a library in an empty file.
  const auto r = Expcap("library add --db " + empty.string() + " --expression happiness --person p1 " +
                        (dir_ / "p1.csv").string());
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

}  // namespace
}  // namespace expcap
