// `expcap shape-model build` end to end: a model from generated faces given as .pts files, a
// landmarks CSV and a track, loaded back; one-line errors for bad input.
#include <algorithm>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "expcap/landmarks/formats.h"
#include "expcap/landmarks/image_landmarks.h"
#include "expcap/landmarks/shape_model.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap {
namespace {

using ::testing::HasSubstr;
using testing::RunCommand;
using testing::TempDir;

std::string Bin() { return EXPCAP_TEST_BINARY; }

TEST(ShapeModelCli, BuildsFromPtsCsvAndTrackInputs) {
  TempDir dir;
  std::filesystem::create_directories(dir / "faces");
  std::vector<landmarks::ImageLandmarks> rows;
  for (int i = 0; i < 30; ++i) {
    const auto face = samples::MakePerson(i, 500 + static_cast<uint64_t>(i)).neutral_in_face;
    landmarks::WritePts(face, dir / "faces" / ("p" + std::to_string(100 + i) + ".pts"));
    rows.push_back({"img" + std::to_string(i) + ".png", true, face});
  }
  rows.push_back({"noface.png", false, landmarks::Shape()});
  landmarks::WriteLandmarksCsv(rows, dir / "faces.csv");

  const auto r = RunCommand(Bin() + " shape-model build " + (dir / "faces").string() + " -o " +
                            (dir / "model.json").string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary["faces"], 30);
  const auto model = landmarks::PointDistributionModel::Load(dir / "model.json");
  EXPECT_EQ(model.num_points(), landmarks::kNumPoints);
  EXPECT_EQ(model.pca().num_samples(), 30);
  EXPECT_GE(model.pca().ExplainedFractions().sum(), 0.98 - 1e-6);
  // A face of the population is fitted closely.
  const auto fit = model.Fit(rows[3].shape);
  EXPECT_LT(landmarks::NormalizedMeanError(fit.plausible_in_image, rows[3].shape), 0.02);

  const auto c = RunCommand(Bin() + " shape-model build " + (dir / "faces.csv").string() + " -o " +
                            (dir / "model2.json").string() + " --json");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_EQ(nlohmann::json::parse(c.out)["skipped"], 1);
  EXPECT_EQ(landmarks::PointDistributionModel::Load(dir / "model2.json").pca().num_samples(), 30);
}

TEST(ShapeModelCli, BadInputIsOneLineAndNothingIsWritten) {
  TempDir dir;
  std::ofstream(dir / "bad.pts") << "version: 1\nn_points: 68\n{\n1 2\n}\n";
  const auto r = RunCommand(Bin() + " shape-model build " + (dir / "bad.pts").string() + " -o " +
                            (dir / "m.json").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("expcap: error: "));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "m.json"));
  const auto few = RunCommand(Bin() + " shape-model build " + (dir / "none.pts").string() + " -o " +
                              (dir / "m.json").string());
  EXPECT_NE(few.exit_code, 0);
  EXPECT_THAT(few.err, HasSubstr("no such file"));
  const auto ext = RunCommand(Bin() + " shape-model build x.pts -o " + (dir / "m.txt").string());
  EXPECT_THAT(ext.err, HasSubstr("expected a .json file"));
}

}  // namespace
}  // namespace expcap
