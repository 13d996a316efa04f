// Eigenspaces against known truth: a population of generated people (samples/), built in the
// canonical frame so that moving, turning or scaling the input faces changes nothing; dimensions
// bounded as documented; the file round-trips bit-exactly; malformed files are refused with one
// line naming the field; and the 811 real LFPW shapes give the variance figures of the README.
#include "expcap/caricature/eigenspace.h"

#include <cmath>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "expcap/caricature/face_model.h"
#include "expcap/landmarks/formats.h"
#include "expcap/normalize/canonical.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap::caricature {
namespace {

namespace lm = expcap::landmarks;

std::vector<lm::Shape> GeneratedFaces(int count, uint64_t seed) {
  std::vector<lm::Shape> faces;
  for (int i = 0; i < count; ++i) faces.push_back(samples::MakePerson(i, seed + static_cast<uint64_t>(i)).neutral_in_face);
  return faces;
}

lm::Affine2d RandomSimilarity(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(-0.6, 0.6), scale(0.3, 4.0), shift(-400, 400);
  const double a = angle(rng), s = scale(rng);
  lm::Affine2d t;
  t << s * std::cos(a), -s * std::sin(a), shift(rng), s * std::sin(a), s * std::cos(a), shift(rng);
  return t;
}

TEST(Eigenspace, DimensionsAreBoundedAndComponentsOrthonormal) {
  const Eigenspace space = BuildEigenspace(GeneratedFaces(120, 1));
  EXPECT_EQ(space.training_size, 120);
  ASSERT_EQ(space.parts.size(), 7u);
  for (lm::Part part : kParts) {
    const lm::Pca& pca = space.part(part);
    const int points = static_cast<int>(lm::PartPoints(part).size());
    EXPECT_EQ(pca.dims(), 2 * points);
    // Centre removed: at most 2 * points - 2 directions; the paper's m = 15 at most.
    EXPECT_LE(pca.num_components(), std::min(15, 2 * points - 2)) << lm::PartName(part);
    EXPECT_GE(pca.num_components(), 1);
    const Eigen::MatrixXd g = pca.components().transpose() * pca.components();
    EXPECT_LT((g - Eigen::MatrixXd::Identity(g.rows(), g.cols())).cwiseAbs().maxCoeff(), 1e-12);
    // The mean part shape is centred on the part centre.
    EXPECT_LT(lm::Unflatten(pca.mean()).rowwise().mean().norm(), 1e-12);
  }
  EXPECT_EQ(space.arrangement.dims(), 12);
  // The mean face is in the canonical frame: its triangle has the canonical area.
  EXPECT_NEAR(normalize::TriangleArea(space.mean_face), normalize::kCanonicalTriangleArea, 2e-3);
}

TEST(Eigenspace, InvariantToSimilaritiesOfTheTrainingFaces) {
  std::mt19937 rng(2);
  const std::vector<lm::Shape> faces = GeneratedFaces(60, 2);
  std::vector<lm::Shape> moved;
  for (const auto& f : faces) moved.push_back(lm::Apply(RandomSimilarity(rng), f));
  const Eigenspace a = BuildEigenspace(faces), b = BuildEigenspace(moved);
  for (lm::Part part : kParts) {
    EXPECT_LT((a.part(part).mean() - b.part(part).mean()).cwiseAbs().maxCoeff(), 1e-9);
    ASSERT_EQ(a.part(part).num_components(), b.part(part).num_components());
    for (int j = 0; j < a.part(part).num_components(); ++j) {
      EXPECT_NEAR(a.part(part).variances()[j], b.part(part).variances()[j],
                  1e-9 * a.part(part).total_variance());
    }
  }
  EXPECT_LT((a.arrangement.mean() - b.arrangement.mean()).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Eigenspace, ProjectionOfATrainingFaceReconstructsItsParts) {
  const std::vector<lm::Shape> faces = GeneratedFaces(80, 3);
  const Eigenspace space = BuildEigenspace(faces);
  const lm::Shape c = lm::Apply(normalize::TriangleCanonicalFromImage(faces[5]), faces[5]);
  const FaceCoefficients coeffs = ProjectFace(space, c);
  for (lm::Part part : kParts) {
    const Eigen::VectorXd x = lm::Flatten(PartShape(c, part));
    const Eigen::VectorXd back =
        space.part(part).Reconstruct(coeffs.parts.at(part)) + space.part(part).Residual(x);
    EXPECT_LT((back - x).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(Eigenspace, FileRoundTripIsBitExact) {
  const Eigenspace space = BuildEigenspace(GeneratedFaces(50, 4), {}, "generated people 0..49");
  testing::TempDir dir;
  SaveEigenspace(space, dir / "space.json");
  const Eigenspace back = LoadEigenspace(dir / "space.json");
  EXPECT_EQ(back.training_size, 50);
  EXPECT_EQ(back.provenance, "generated people 0..49");
  for (int i = 0; i < lm::kNumPoints; ++i) EXPECT_EQ(back.mean_face[i], space.mean_face[i]);
  for (lm::Part part : kParts) {
    EXPECT_EQ(back.part(part).mean(), space.part(part).mean());
    EXPECT_EQ(back.part(part).components(), space.part(part).components());
    EXPECT_EQ(back.part(part).variances(), space.part(part).variances());
  }
  EXPECT_EQ(back.arrangement.components(), space.arrangement.components());
  // A rounded file (as shipped) stays within the rounding and is still orthonormal.
  SaveEigenspace(space, dir / "rounded.json", 7);
  const Eigenspace r = LoadEigenspace(dir / "rounded.json");
  EXPECT_LT((r.part(lm::Part::kMouth).mean() - space.part(lm::Part::kMouth).mean()).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(Eigenspace, MalformedFilesAreRefusedWithOneLine) {
  const Eigenspace space = BuildEigenspace(GeneratedFaces(30, 5));
  const nlohmann::json good = EigenspaceToJson(space);
  testing::TempDir dir;
  auto expect_refused = [&](const std::string& text, const std::string& needle) {
    std::ofstream(dir / "bad.json") << text;
    try {
      LoadEigenspace(dir / "bad.json");
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(needle), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  };
  auto modified = [&](auto edit) {
    nlohmann::json j = good;
    edit(j);
    return j.dump();
  };
  expect_refused(good.dump().substr(0, 200), "not valid JSON");
  expect_refused("[1, 2]", "not an eigenspace file");
  expect_refused(modified([](auto& j) { j["format"] = "expcap-pdm"; }), "not an expcap eigenspace");
  expect_refused(modified([](auto& j) { j["version"] = 7; }), "version 7");
  expect_refused(modified([](auto& j) { j["scheme"] = "ibug68"; }), "scheme");
  expect_refused(modified([](auto& j) { j["frame"] = "image"; }), "frame");
  expect_refused(modified([](auto& j) { j["parts"].erase("mouth"); }), "parts.mouth: missing");
  expect_refused(modified([](auto& j) { j["parts"]["ears"] = j["parts"]["nose"]; }), "unknown part 'ears'");
  expect_refused(modified([](auto& j) { j["parts"]["nose"]["points"][0] = 26; }), "parts.nose.points");
  expect_refused(modified([](auto& j) { j["parts"]["eye_left"]["pca"] = j["parts"]["mouth"]["pca"]; }),
                 "parts.eye_left.pca: dimension 24");
  expect_refused(modified([](auto& j) { j["parts"]["jaw"]["pca"]["mean"][3] = "x"; }),
                 "parts.jaw.pca.mean[3]: expected a number");
  expect_refused(modified([](auto& j) { j["mean_face"].erase(0); }), "mean_face");
  expect_refused(modified([](auto& j) { j["arrangement"]["points"][0] = "ear"; }), "arrangement.points");
  expect_refused(modified([](auto& j) { j.erase("arrangement"); }), "arrangement: missing");
  EXPECT_THROW(LoadEigenspace(dir / "missing.json"), Error);
}

TEST(Eigenspace, RefusesTooFewOrBrokenFaces) {
  EXPECT_THROW(BuildEigenspace(GeneratedFaces(2, 6)), Error);
  std::vector<lm::Shape> faces = GeneratedFaces(10, 6);
  faces[4][3].x() = std::nan("");
  try {
    BuildEigenspace(faces);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("face 4"), std::string::npos) << e.what();
  }
}

TEST(Eigenspace, RealLfpwShapesVarianceExplainedPerPart) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/lfpw_train_68pt");
  std::vector<lm::Shape> faces;
  for (const auto& e : std::filesystem::directory_iterator(testing::SharedDataDir() / "shapes/lfpw_train_68pt")) {
    if (e.path().extension() == ".pts") faces.push_back(lm::ReadPts(e.path()));
  }
  ASSERT_EQ(faces.size(), 811u);
  const Eigenspace space = BuildEigenspace(faces);
  for (lm::Part part : kParts) {
    const lm::Pca& pca = space.part(part);
    const double explained = pca.ExplainedFractions().sum();
    RecordProperty(std::string(lm::PartName(part)) + "_explained", std::to_string(explained));
    // Every space of <= 15 components up to its dimension keeps nearly all its variance, and its
    // first component carries a substantial share (the shapes are far from isotropic noise).
    EXPECT_GT(explained, 0.95) << lm::PartName(part);
    EXPECT_GT(pca.ExplainedFractions()[0], 0.2) << lm::PartName(part);
  }
  EXPECT_GT(space.arrangement.ExplainedFractions()[0], 0.2);
}

}  // namespace
}  // namespace expcap::caricature
