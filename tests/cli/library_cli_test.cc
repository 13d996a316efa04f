// End to end: `expcap library ...` and `expcap retarget` as a user runs them, on synthetic
// people with known ground truth (expcap::samples).
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "../library/library_test_util.h"
#include "expcap/landmarks/formats.h"
#include "test_support.h"

namespace expcap {
namespace {

using library::testing::ImageFromFace;
using library::testing::SyntheticTrack;
using library::testing::TrueShapeInImage;
using samples::Expression;

// The expcap program: EXPCAP_BIN when set, else the path CMake compiled in (ctest drops the
// second ENVIRONMENT entry of expcap_add_test).
std::string Bin() {
  const auto from_env = expcap::testing::ExpcapBinary();
  return from_env.empty() ? std::string(EXPCAP_TEST_BINARY) : from_env.string();
}

expcap::testing::CommandResult Expcap(const std::string& args) {
  return expcap::testing::RunCommand(Bin() + " -q " + args);
}

std::string ReadBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

size_t CountLines(const std::string& s) { return static_cast<size_t>(std::count(s.begin(), s.end(), '\n')); }

class LibraryCli : public ::testing::Test {
 protected:
  void SetUp() override {
    db_ = (dir_ / "lib.sqlite").string();
  }
  // Adds person `id`'s happiness track (a CSV of `frames` frames) and returns the command result.
  expcap::testing::CommandResult AddPerson(int id, int frames) {
    const samples::Person p = samples::MakePerson(id, 500 + id);
    const auto track = dir_ / ("p" + std::to_string(id) + ".csv");
    landmarks::WriteTrackCsv(SyntheticTrack(p, Expression::kHappiness, frames, ImageFromFace(3.0 * id, 1.0 + 0.05 * id, 320, 240)),
                             track);
    return Expcap("library add --db " + db_ + " --expression happiness --person p" + std::to_string(id) +
               " " + track.string());
  }
  expcap::testing::TempDir dir_;
  std::string db_;
};

TEST_F(LibraryCli, AddAverageRetargetExportImportRemove) {
  for (int id = 1; id <= 4; ++id) {
    const auto r = AddPerson(id, 8 + 2 * id);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("added entry " + std::to_string(id)), std::string::npos) << r.out;
  }
  auto r = Expcap("library list --db " + db_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(CountLines(r.out), 1u + 4u + 1u) << r.out;  // header, 4 entries, summary
  EXPECT_NE(r.out.find("p3"), std::string::npos);

  r = Expcap("library show --db " + db_ + " 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("person 'p2'"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find((dir_ / "p2.csv").string()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sha256"), std::string::npos) << r.out;

  r = Expcap("library average --db " + db_ + " --expression happiness --frames 11");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = Expcap("library show --db " + db_ + " --average happiness");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("4 contributors"), std::string::npos) << r.out;

  // Retarget onto a fifth person's neutral face given as a .pts file.
  const samples::Person target = samples::MakePerson(0, 77);
  const landmarks::Affine2d pose = ImageFromFace(-6, 1.2, 300, 260);
  const landmarks::Shape neutral = TrueShapeInImage(target, Expression::kHappiness, 0.0, pose);
  const landmarks::Shape real = TrueShapeInImage(target, Expression::kHappiness, 1.0, pose);
  landmarks::WritePts(neutral, dir_ / "face.pts");
  const auto out_csv = dir_ / "out.csv";
  r = Expcap("retarget --db " + db_ + " --expression happiness --face " + (dir_ / "face.pts").string() +
          " -o " + out_csv.string() + " --overlay " + (dir_ / "overlay.png").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const landmarks::ShapeSequence out = landmarks::ReadTrackCsv(out_csv);
  ASSERT_EQ(out.frames.size(), 11u);
  EXPECT_LT(landmarks::NormalizedMeanError(out.frames.back().shape, real),
            0.6 * landmarks::NormalizedMeanError(neutral, real));
  EXPECT_EQ(ReadBytes(dir_ / "overlay.png").substr(1, 3), "PNG");
  // --gain 0 gives the neutral face in every frame; --person uses that person's own expression.
  r = Expcap("retarget --db " + db_ + " --expression happiness --person p2 --gain 0 --frames 5 --face " +
          (dir_ / "face.pts").string() + " -o " + (dir_ / "still.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const landmarks::ShapeSequence still = landmarks::ReadTrackCsv(dir_ / "still.csv");
  ASSERT_EQ(still.frames.size(), 5u);
  for (const auto& f : still.frames) EXPECT_LT(landmarks::NormalizedMeanError(f.shape, neutral), 1e-6);

  // Export in both formats and import each into a fresh library: the same listing.
  const std::string listing = Expcap("library list --db " + db_ + " --json").out;
  for (const std::string& format : std::vector<std::string>{"json", "csv"}) {
    const auto exported = dir_ / ("export-" + format + (format == "json" ? ".json" : ""));
    r = Expcap("library export --db " + db_ + " --format " + format + " -o " + exported.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string db2 = (dir_ / ("copy-" + format + ".sqlite")).string();
    r = Expcap("library import --db " + db2 + " " + exported.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(Expcap("library list --db " + db2 + " --json").out, listing) << format;
  }

  r = Expcap("library remove --db " + db_ + " 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = Expcap("library list --db " + db_);
  EXPECT_EQ(CountLines(r.out), 1u + 3u + 1u) << r.out;
  EXPECT_EQ(Expcap("library remove --db " + db_ + " 3").exit_code, 1);
}

TEST_F(LibraryCli, FilesThatAreNotLibrariesAreRefusedAndLeftUnchanged) {
  ASSERT_EQ(AddPerson(1, 4).exit_code, 0);  // makes p1.csv (and the library)
  const auto text = dir_ / "notes.txt";
  std::ofstream(text) << "some notes, not a database\n";
  const auto not_sqlite = dir_ / "p1.csv";
  for (const auto& bad : {text, not_sqlite}) {
    const std::string before = ReadBytes(bad);
    for (const std::string& cmd :
         {"library list --db " + bad.string(),
          "library add --db " + bad.string() + " --expression x --person y " + (dir_ / "p1.csv").string()}) {
      const auto r = Expcap(cmd);
      EXPECT_EQ(r.exit_code, 1) << cmd;
      EXPECT_NE(r.err.find("not an SQLite database"), std::string::npos) << r.err;
      EXPECT_EQ(CountLines(r.err), 1u) << r.err;  // the one-line error, nothing before it
    }
    EXPECT_EQ(ReadBytes(bad), before) << bad;
  }
}

TEST_F(LibraryCli, ClearErrorsForBadArguments) {
  ASSERT_EQ(AddPerson(1, 4).exit_code, 0);
  auto r = Expcap("library add --db " + db_ + " --expression x --person y " + (dir_ / "absent.csv").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("absent.csv"), std::string::npos) << r.err;
  r = Expcap("library add --db " + db_ + " --expression x --person y --frames 3-4 " + (dir_ / "p1.csv").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--frames"), std::string::npos) << r.err;
  r = Expcap("retarget --db " + db_ + " --expression happiness --face " + (dir_ / "p1.csv").string() + " -o " +
          (dir_ / "o.csv").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("expcap library average"), std::string::npos) << r.err;
  r = Expcap("library list --db " + (dir_ / "absent.sqlite").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "absent.sqlite"));
  r = Expcap("library export --db " + db_ + " --format xml -o " + (dir_ / "x").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--format"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace expcap

namespace expcap {
namespace {

// The retargeting check on real faces (scripts/eval_retarget.sh: dlib shapes of the smiling
// people in shared/data/videos, leave-one-out). The average smile of the others must bring the
// held-out person's mouth closer to their real smile than their neutral mouth is (pose-normalised
// NME of points 47-58, mean over people). The whole-face figures are reported by the script;
// see the library README for why they do not improve on this data.
TEST(LibraryRealData, AverageSmileMovesTheMouthTowardsTheRealSmile) {
  EXPCAP_REQUIRE_SHARED_DATA("videos");
  expcap::testing::TempDir dir;
  const auto r = expcap::testing::RunCommand(
      "EXPCAP='" + Bin() + "' EXPCAP_SHARED_DATA='" + expcap::testing::SharedDataDir().string() +
      "' bash '" EXPCAP_SOURCE_DIR "/scripts/eval_retarget.sh' unused '" + dir.path().string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  // "mean    |  img_r  img_n |  pose_r  pose_n |  mouth_r  mouth_n   (N people)"
  const auto at = r.out.find("\nmean");
  ASSERT_NE(at, std::string::npos) << r.out;
  std::string line = r.out.substr(at + 1, r.out.find('\n', at + 1) - at - 1);
  for (char& c : line) {
    if (c == '|') c = ' ';
  }
  std::istringstream in(line);
  std::string label;
  double img_r, img_n, pose_r, pose_n, mouth_r, mouth_n;
  ASSERT_TRUE(in >> label >> img_r >> img_n >> pose_r >> pose_n >> mouth_r >> mouth_n) << line;
  RecordProperty("mouth_nme_retargeted", std::to_string(mouth_r));
  RecordProperty("mouth_nme_neutral", std::to_string(mouth_n));
  RecordProperty("face_nme_retargeted", std::to_string(pose_r));
  RecordProperty("face_nme_neutral", std::to_string(pose_n));
  EXPECT_LT(mouth_r, 0.9 * mouth_n) << r.out;
}

}  // namespace
}  // namespace expcap
