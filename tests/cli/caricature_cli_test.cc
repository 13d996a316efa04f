// `expcap eigenspace build/show` and `expcap caricature` end to end: what the program writes is what
// the library computes on the same faces (generated people with known points), every input kind
// (points file, image through the landmarker, landmarks CSV batch), and one-line errors with
// nothing written for bad input.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "expcap/caricature/caricature.h"
#include "expcap/caricature/constraints.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/landmarks/formats.h"
#include "expcap/landmarks/image_landmarks.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap {
namespace {

namespace fs = std::filesystem;
namespace lm = landmarks;
namespace car = caricature;
using ::testing::HasSubstr;
using testing::RunCommand;
using testing::TempDir;

std::string Bin() { return EXPCAP_TEST_BINARY; }

// Generated neutral faces (face frame pixels, IOD about 100), a population with known points.
std::vector<lm::Shape> People(int n, uint64_t seed) {
  std::vector<lm::Shape> out;
  for (int i = 0; i < n; ++i) out.push_back(samples::MakePerson(i, seed + static_cast<uint64_t>(i)).neutral_in_face);
  return out;
}

// Largest point distance between two shapes, in units of b's inter-ocular distance.
double MaxErrorIod(const lm::Shape& a, const lm::Shape& b) {
  double worst = 0;
  for (int i = 0; i < lm::kNumPoints; ++i) worst = std::max(worst, (a[i] - b[i]).norm());
  return worst / b.InterOcularDistance();
}

int Lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

// A failed command: non-zero exit, exactly one line "expcap: error: ..." containing `what`.
void ExpectOneLineError(const testing::CommandResult& r, const std::string& what) {
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("expcap: error: "));
  EXPECT_THAT(r.err, HasSubstr(what));
  EXPECT_EQ(Lines(r.err), 1) << r.err;
}

TEST(EigenspaceCli, BuildWritesWhatTheLibraryBuildsAndShowReportsIt) {
  TempDir dir;
  fs::create_directories(dir / "faces");
  const auto faces = People(40, 900);
  for (size_t i = 0; i < faces.size(); ++i) {
    lm::WritePts(faces[i], dir / "faces" / ("p" + std::to_string(100 + i) + ".pts"));
  }
  const auto r = RunCommand(Bin() + " eigenspace build " + (dir / "faces").string() + " -o " +
                            (dir / "space.json").string() + " --digits 0 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["faces"], 40);
  const car::Eigenspace got = car::LoadEigenspace(dir / "space.json");
  const car::Eigenspace want = car::BuildEigenspace(faces);  // same faces, name order = index order
  EXPECT_EQ(got.training_size, 40);
  for (lm::Part p : lm::kAllParts) {
    ASSERT_EQ(got.part(p).num_components(), want.part(p).num_components()) << lm::PartName(p);
    EXPECT_LT((got.part(p).mean() - want.part(p).mean()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((got.part(p).variances() - want.part(p).variances()).cwiseAbs().maxCoeff(), 1e-12);
  }
  EXPECT_LT(MaxErrorIod(got.mean_face, want.mean_face), 1e-12);

  const auto show = RunCommand(Bin() + " eigenspace show " + (dir / "space.json").string() + " --json --picture " +
                               (dir / "components.png").string());
  ASSERT_EQ(show.exit_code, 0) << show.err;
  const auto j = nlohmann::json::parse(show.out);
  EXPECT_EQ(j["training_size"], 40);
  ASSERT_EQ(j["spaces"].size(), 8u);  // seven parts and the arrangement
  const auto& mouth = j["spaces"]["mouth"];
  EXPECT_EQ(mouth["components"], want.part(lm::Part::kMouth).num_components());
  EXPECT_NEAR(mouth["explained"].get<double>(), want.part(lm::Part::kMouth).ExplainedFractions().sum(), 1e-9);
  const cv::Mat picture = cv::imread((dir / "components.png").string());
  EXPECT_GT(picture.cols, 500);
  EXPECT_GT(picture.rows, 8 * 100);  // one row per space

  // The plain-text table names every space.
  const auto text = RunCommand(Bin() + " eigenspace show " + (dir / "space.json").string());
  ASSERT_EQ(text.exit_code, 0) << text.err;
  for (const char* name : {"jaw", "brow_left", "brow_right", "nose", "eye_left", "eye_right", "mouth", "arrangement"}) {
    EXPECT_THAT(text.out, HasSubstr(name));
  }
}

TEST(EigenspaceCli, BadInputIsOneLineAndNothingIsWritten) {
  TempDir dir;
  const auto faces = People(2, 950);
  lm::WritePts(faces[0], dir / "a.pts");
  lm::WritePts(faces[1], dir / "b.pts");
  ExpectOneLineError(RunCommand(Bin() + " -q eigenspace build " + (dir / "a.pts").string() + " " +
                                (dir / "b.pts").string() + " -o " + (dir / "s.json").string()),
                     "3");  // fewer than 3 faces
  EXPECT_FALSE(fs::exists(dir / "s.json"));
  ExpectOneLineError(RunCommand(Bin() + " eigenspace build " + (dir / "missing.pts").string() + " -o " +
                                (dir / "s.json").string()),
                     "missing.pts");
  EXPECT_FALSE(fs::exists(dir / "s.json"));
  std::ofstream(dir / "bad.json") << R"({"format": "expcap-eigenspace", "version": 1})";
  ExpectOneLineError(RunCommand(Bin() + " eigenspace show " + (dir / "bad.json").string() + " --picture " +
                                (dir / "p.png").string()),
                     "bad.json");
  EXPECT_FALSE(fs::exists(dir / "p.png"));
}

TEST(CaricatureCli, OneFaceIsTheLibrarysCaricatureWithReportAndPoints) {
  TempDir dir;
  const auto faces = People(3, 300);
  lm::WritePts(faces[1], dir / "face.pts");
  const auto r = RunCommand(Bin() + " caricature " + (dir / "face.pts").string() + " -o " + (dir / "c.svg").string() +
                            " --csv " + (dir / "c.csv").string() + " --json --part mouth=3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  car::CaricatureOptions options;
  options.part_shape[lm::Part::kMouth] = 3;
  const car::Caricature want = car::MakeCaricature(faces[1], car::DefaultEigenspace(), options);
  const auto rows = lm::ReadLandmarksCsv(dir / "c.csv");
  ASSERT_EQ(rows.size(), 1u);
  ASSERT_TRUE(rows[0].success);
  // The CSV keeps full precision: the library's caricature in the input's pixels.
  EXPECT_LT(MaxErrorIod(rows[0].shape, want.in_image), 1e-9);
  // A caricature, not the face: clearly away from it, and sound.
  EXPECT_GT(MaxErrorIod(rows[0].shape, faces[1]), 0.05);
  EXPECT_TRUE(car::CheckConstraints(rows[0].shape).empty());
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["caricature"]["adjustment"].contains("before"));
  EXPECT_TRUE(j["caricature"]["adjustment"]["after"].empty());
  EXPECT_NEAR(j["caricature"]["size_ratio"]["mouth"]["width"].get<double>(),
              want.size_ratio.at(lm::Part::kMouth).x(), 1e-12);
  std::ifstream svg(dir / "c.svg");
  const std::string text((std::istreambuf_iterator<char>(svg)), std::istreambuf_iterator<char>());
  EXPECT_THAT(text, HasSubstr("<svg"));
  EXPECT_THAT(text, HasSubstr("<path"));

  // Intensity 1 everywhere: the face itself (issue 8: to 1e-9 IOD).
  const auto same = RunCommand(Bin() + " -q caricature " + (dir / "face.pts").string() + " -o " +
                               (dir / "same.png").string() + " --shape 1 --arrangement 1 --csv " +
                               (dir / "same.csv").string());
  ASSERT_EQ(same.exit_code, 0) << same.err;
  EXPECT_LT(MaxErrorIod(lm::ReadLandmarksCsv(dir / "same.csv")[0].shape, faces[1]), 1e-9);
  EXPECT_FALSE(cv::imread((dir / "same.png").string()).empty());
}

TEST(CaricatureCli, OwnEigenspaceAndLandmarksCsvBatchKeepRowsInOrder) {
  TempDir dir;
  fs::create_directories(dir / "faces");
  const auto faces = People(25, 400);
  for (size_t i = 0; i < faces.size(); ++i) {
    lm::WritePts(faces[i], dir / "faces" / ("p" + std::to_string(100 + i) + ".pts"));
  }
  ASSERT_EQ(RunCommand(Bin() + " -q eigenspace build " + (dir / "faces").string() + " -o " +
                       (dir / "space.json").string() + " --digits 0")
                .exit_code,
            0);
  std::vector<lm::ImageLandmarks> rows;
  for (int i = 0; i < 4; ++i) rows.push_back({"img" + std::to_string(i) + ".png", true, faces[static_cast<size_t>(i)]});
  rows.insert(rows.begin() + 2, lm::ImageLandmarks{"noface.png", false, lm::Shape()});
  lm::WriteLandmarksCsv(rows, dir / "in.csv");
  const auto r = RunCommand(Bin() + " caricature " + (dir / "in.csv").string() + " --space " +
                            (dir / "space.json").string() + " --shape 3 --arrangement 2 -o " +
                            (dir / "drawings").string() + " --format png --csv " + (dir / "out.csv").string() +
                            " --json --sheet " + (dir / "sheet.png").string() + " --sheet-intensities 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const car::Eigenspace space = car::LoadEigenspace(dir / "space.json");
  car::CaricatureOptions options;
  options.shape = 3;
  options.arrangement = 2;
  const auto out = lm::ReadLandmarksCsv(dir / "out.csv");
  ASSERT_EQ(out.size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(out[i].image, rows[i].image);
    ASSERT_EQ(out[i].success, rows[i].success) << i;
    if (!rows[i].success) continue;
    EXPECT_LT(MaxErrorIod(out[i].shape, car::MakeCaricature(rows[i].shape, space, options).in_image), 1e-9) << i;
    EXPECT_TRUE(car::CheckConstraints(out[i].shape).empty()) << i;
    EXPECT_FALSE(cv::imread((dir / "drawings" / ("img" + std::to_string(i < 2 ? i : i - 1) + ".png")).string()).empty());
  }
  EXPECT_FALSE(fs::exists(dir / "drawings" / "noface.png"));
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), rows.size());
  EXPECT_EQ(j[2]["error"], "no face");
  // The sheet: one row of four cells (input, mean, shapes 2x, + arrangement 2x) per drawn face.
  const cv::Mat sheet = cv::imread((dir / "sheet.png").string());
  ASSERT_FALSE(sheet.empty());
  EXPECT_GT(sheet.rows, 4 * 200);
  EXPECT_LT(sheet.cols, 5 * 200 + 6 * 12);
}

TEST(CaricatureCli, ImageThroughTheLandmarkerIsCloseToTheTruthsCaricature) {
  TempDir dir;
  samples::ClipOptions clip;
  clip.frames = 1;
  const samples::Person person = samples::MakePerson(3, 77);
  const samples::ClipGenerator generator(person, clip);
  lm::Shape truth;
  ASSERT_TRUE(cv::imwrite((dir / "face.png").string(), generator.RenderFrame(0, &truth)));
  const auto r = RunCommand(Bin() + " -q caricature " + (dir / "face.png").string() + " -o " +
                            (dir / "c.png").string() + " --side-image --hair " + (dir / "face.png").string() +
                            " --csv " + (dir / "c.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = lm::ReadLandmarksCsv(dir / "c.csv");
  ASSERT_EQ(rows.size(), 1u);
  ASSERT_TRUE(rows[0].success);
  EXPECT_EQ(fs::path(rows[0].image).filename(), "face.png");
  // The landmarker's points differ from the truth by a few % of the IOD; the caricature of the
  // truth and the caricature of the found points should differ by about as much, not more.
  const lm::Shape want = car::MakeCaricature(truth, car::DefaultEigenspace()).in_image;
  double mean = 0;
  for (int i = 0; i < lm::kNumPoints; ++i) mean += (rows[0].shape[i] - want[i]).norm();
  mean /= lm::kNumPoints * truth.InterOcularDistance();
  EXPECT_LT(mean, 0.12);
  // With the photograph beside it the drawing is wider than tall.
  const cv::Mat drawing = cv::imread((dir / "c.png").string());
  ASSERT_FALSE(drawing.empty());
  EXPECT_GT(drawing.cols, drawing.rows);
}

TEST(CaricatureCli, BadInputIsOneLineErrorAndNothingIsWritten) {
  TempDir dir;
  const auto faces = People(3, 500);
  lm::WritePts(faces[0], dir / "good.pts");
  const std::string out = " -o " + (dir / "c.svg").string() + " --csv " + (dir / "c.csv").string();
  auto nothing_written = [&] {
    EXPECT_FALSE(fs::exists(dir / "c.svg"));
    EXPECT_FALSE(fs::exists(dir / "c.csv"));
    EXPECT_FALSE(fs::exists(dir / "drawings"));
  };
  ExpectOneLineError(RunCommand(Bin() + " caricature " + (dir / "missing.pts").string() + out), "missing.pts");
  nothing_written();

  // Ten points where the scheme has 59 (or iBUG's 68).
  std::vector<Eigen::Vector2d> ten(10, Eigen::Vector2d(1, 2));
  for (int i = 0; i < 10; ++i) ten[static_cast<size_t>(i)] = Eigen::Vector2d(10.0 * i, 5.0 * i * i);
  lm::WritePtsRaw(ten, dir / "ten.pts");
  ExpectOneLineError(RunCommand(Bin() + " caricature " + (dir / "ten.pts").string() + out), "ten.pts");
  nothing_written();

  // NaN in a points file, and in a landmarks CSV row that claims success.
  {
    std::ifstream in(dir / "good.pts");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t brace = text.find('{');
    const size_t line = text.find('\n', brace + 2);
    text.replace(brace + 2, line - (brace + 2), "nan 12.5");
    std::ofstream(dir / "nan.pts") << text;
  }
  ExpectOneLineError(RunCommand(Bin() + " caricature " + (dir / "nan.pts").string() + out), "nan.pts");
  nothing_written();
  {
    lm::WriteLandmarksCsv({{"a.png", true, faces[0]}, {"b.png", true, faces[1]}}, dir / "nan.csv");
    std::ifstream in(dir / "nan.csv");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t row = text.find("b.png,1,");
    const size_t comma = text.find(',', row + 8);
    text.replace(row + 8, comma - (row + 8), "nan");
    std::ofstream(dir / "nan.csv") << text;
  }
  const std::string batch_out = " -o " + (dir / "drawings").string() + " --csv " + (dir / "c.csv").string();
  ExpectOneLineError(RunCommand(Bin() + " caricature " + (dir / "nan.csv").string() + batch_out), "nan.csv");
  nothing_written();

  // A batch whose third face cannot be normalised (all points on one spot): the first two are
  // not written either.
  lm::Shape degenerate = faces[2];
  for (int i = 0; i < lm::kNumPoints; ++i) degenerate[i] = Eigen::Vector2d(50, 50);
  lm::WriteLandmarksCsv({{"a.png", true, faces[0]}, {"b.png", true, faces[1]}, {"c.png", true, degenerate}},
                        dir / "degenerate.csv");
  // (-q: without it a batch draws its progress bar on stderr before the error.)
  ExpectOneLineError(RunCommand(Bin() + " -q caricature " + (dir / "degenerate.csv").string() + batch_out), "c.png");
  nothing_written();

  // Malformed eigenspaces: not JSON, another format, a part missing.
  std::ofstream(dir / "garbage.json") << "{ not json";
  ExpectOneLineError(RunCommand(Bin() + " caricature " + (dir / "good.pts").string() + " --space " +
                                (dir / "garbage.json").string() + out),
                     "garbage.json");
  nothing_written();
  std::ofstream(dir / "other.json") << R"({"format": "expcap-pdm", "version": 1})";
  ExpectOneLineError(RunCommand(Bin() + " caricature " + (dir / "good.pts").string() + " --space " +
                                (dir / "other.json").string() + out),
                     "format");
  nothing_written();
  {
    nlohmann::json space = car::EigenspaceToJson(car::DefaultEigenspace(), 7);
    space["parts"].erase("mouth");
    std::ofstream(dir / "nomouth.json") << space.dump();
  }
  ExpectOneLineError(RunCommand(Bin() + " caricature " + (dir / "good.pts").string() + " --space " +
                                (dir / "nomouth.json").string() + out),
                     "mouth");
  nothing_written();

  // Options: a negative intensity, an unknown part, a single face with a folder-like -o.
  ExpectOneLineError(RunCommand(Bin() + " caricature " + (dir / "good.pts").string() + " --shape -1" + out), "shape");
  ExpectOneLineError(RunCommand(Bin() + " caricature " + (dir / "good.pts").string() + " --part lips=2" + out),
                     "lips");
  ExpectOneLineError(RunCommand(Bin() + " caricature " + (dir / "good.pts").string() + " -o " +
                                (dir / "c.txt").string()),
                     ".svg");
  ExpectOneLineError(RunCommand(Bin() + " caricature " + (dir / "good.pts").string() + out + " --sheet " +
                                (dir / "s.jpg").string()),
                     "--sheet");
  nothing_written();
  // The input is never overwritten.
  auto read = [](const fs::path& p) {
    std::ifstream in(p);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  const std::string before = read(dir / "good.pts");
  ExpectOneLineError(RunCommand(Bin() + " caricature " + (dir / "good.pts").string() + " -o " +
                                (dir / "c.svg").string() + " --csv " + (dir / "good.pts").string()),
                     ".csv");
  EXPECT_EQ(read(dir / "good.pts"), before);
}

}  // namespace
}  // namespace expcap
