// The caricature against the properties the method promises (paper 3, issue 8): faithful at
// intensity 1 to 1e-9 IOD, distance from the mean monotone in the intensity, shape-only leaves the
// arrangement and arrangement-only leaves the part shapes, the ratio-of-score rules behave as
// documented, and the merge adjustment leaves a sound face.
#include "expcap/caricature/caricature.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "expcap/caricature/constraints.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/caricature/face_model.h"
#include "expcap/landmarks/formats.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap::caricature {
namespace {

namespace lm = expcap::landmarks;

std::vector<lm::Shape> GeneratedFaces(int count, uint64_t seed) {
  std::vector<lm::Shape> faces;
  for (int i = 0; i < count; ++i) {
    faces.push_back(samples::MakePerson(i, seed + static_cast<uint64_t>(i)).neutral_in_face);
  }
  return faces;
}

// A face in an image: a generated person, turned, scaled and moved.
lm::Shape InImage(const lm::Shape& face, double angle, double scale, Eigen::Vector2d shift) {
  lm::Affine2d t;
  t << scale * std::cos(angle), -scale * std::sin(angle), shift.x(), scale * std::sin(angle),
      scale * std::cos(angle), shift.y();
  return lm::Apply(t, face);
}

class CaricatureTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { space_ = new Eigenspace(BuildEigenspace(GeneratedFaces(200, 100))); }
  static void TearDownTestSuite() { delete space_; }
  static const Eigenspace& space() { return *space_; }
  // Held-out people (not in the training population), in image pixels.
  static std::vector<lm::Shape> Inputs() {
    std::vector<lm::Shape> out;
    const auto faces = GeneratedFaces(20, 9000);
    for (size_t i = 0; i < faces.size(); ++i) {
      out.push_back(InImage(faces[i], 0.05 * static_cast<double>(i) - 0.4, 1.5 + 0.1 * static_cast<double>(i),
                            {320.0 + static_cast<double>(i), 240.0}));
    }
    return out;
  }
  static inline Eigenspace* space_ = nullptr;
};

double MaxDistanceIod(const lm::Shape& a, const lm::Shape& b) {
  double worst = 0.0;
  for (int i = 0; i < lm::kNumPoints; ++i) worst = std::max(worst, (a[i] - b[i]).norm());
  return worst / b.InterOcularDistance();
}

TEST_F(CaricatureTest, IntensityOneReproducesTheInput) {
  CaricatureOptions options;
  options.shape = 1.0;
  options.arrangement = 1.0;
  for (bool zero_rule : {false}) {
    options.zero_below_threshold = zero_rule;
    for (ScoreRule rule : {ScoreRule::kSigma, ScoreRule::kShare}) {
      options.rule = rule;
      for (const lm::Shape& face : Inputs()) {
        const Caricature c = MakeCaricature(face, space(), options);
        EXPECT_LT(MaxDistanceIod(c.merged_in_canonical, c.input_in_canonical), 1e-9);
        if (c.adjustment.before.empty()) {
          EXPECT_LT(MaxDistanceIod(c.in_image, face), 1e-9);
        }
        for (const auto& [part, ratio] : c.size_ratio) {
          EXPECT_NEAR(ratio.x(), 1.0, 1e-9);
          EXPECT_NEAR(ratio.y(), 1.0, 1e-9);
        }
      }
    }
  }
}

TEST_F(CaricatureTest, DistanceFromTheMeanGrowsWithIntensity) {
  CaricatureOptions options;
  options.adjust = false;
  for (const lm::Shape& face : Inputs()) {
    std::map<lm::Part, double> last_part;
    double last_arrangement = -1.0;
    for (double k : {0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0}) {
      options.shape = k;
      options.arrangement = k;
      const Caricature c = MakeCaricature(face, space(), options);
      for (lm::Part part : kParts) {
        const double d =
            (lm::Flatten(PartShape(c.merged_in_canonical, part)) - space().part(part).mean()).norm();
        if (last_part.count(part)) {
          EXPECT_GE(d, last_part[part] - 1e-12) << lm::PartName(part) << " at " << k;
        }
        last_part[part] = d;
      }
      const double da =
          (lm::Flatten(ArrangementMatrix(c.merged_in_canonical)) - space().arrangement.mean()).norm();
      EXPECT_GE(da, last_arrangement - 1e-12) << "arrangement at " << k;
      last_arrangement = da;
    }
  }
}

TEST_F(CaricatureTest, ExaggerationMovesAwayFromTheMeanAndIntensityZeroGivesIt) {
  CaricatureOptions options;
  options.adjust = false;
  options.shape = 0.0;
  options.arrangement = 0.0;
  options.sigma_threshold = 0.0;  // every component fully scaled
  options.sigma_full = 1e-9;
  for (const lm::Shape& face : Inputs()) {
    const Caricature c = MakeCaricature(face, space(), options);
    // What is left is the residual outside the m components only.
    for (lm::Part part : kParts) {
      const Eigen::VectorXd x = lm::Flatten(PartShape(c.input_in_canonical, part));
      const Eigen::VectorXd got = lm::Flatten(PartShape(c.merged_in_canonical, part));
      EXPECT_LT((got - space().part(part).mean() - space().part(part).Residual(x)).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST_F(CaricatureTest, ShapeOnlyKeepsTheArrangementPoints) {
  CaricatureOptions options;
  options.shape = 3.0;
  options.arrangement = 1.0;
  for (const lm::Shape& face : Inputs()) {
    const Caricature c = MakeCaricature(face, space(), options);
    const auto before = c.input_in_canonical.ArrangementPoints();
    const auto merged = c.merged_in_canonical.ArrangementPoints();
    const auto after = c.in_canonical.ArrangementPoints();
    const double iod = c.input_in_canonical.InterOcularDistance();
    for (int k = 0; k < lm::kNumArrangementPoints; ++k) {
      EXPECT_LT((merged[static_cast<size_t>(k)] - before[static_cast<size_t>(k)]).norm(), 1e-12);
      // After the adjustment: moved at most by what the adjustment reports.
      EXPECT_LE((after[static_cast<size_t>(k)] - before[static_cast<size_t>(k)]).norm() / iod,
                c.adjustment.max_displacement_iod + 1e-12);
    }
    // And the shapes did change.
    EXPECT_GT(MaxDistanceIod(c.merged_in_canonical, c.input_in_canonical), 1e-3);
  }
}

TEST_F(CaricatureTest, ArrangementOnlyKeepsThePartShapes) {
  CaricatureOptions options;
  options.shape = 1.0;
  options.arrangement = 3.0;
  for (const lm::Shape& face : Inputs()) {
    const Caricature c = MakeCaricature(face, space(), options);
    for (lm::Part part : kParts) {
      EXPECT_LT((PartShape(c.merged_in_canonical, part) - PartShape(c.input_in_canonical, part))
                    .cwiseAbs()
                    .maxCoeff(),
                1e-12)
          << lm::PartName(part);
    }
    const auto a = c.input_in_canonical.ArrangementPoints(), b = c.merged_in_canonical.ArrangementPoints();
    double moved = 0.0;
    for (int k = 0; k < lm::kNumArrangementPoints; ++k) {
      moved = std::max(moved, (a[static_cast<size_t>(k)] - b[static_cast<size_t>(k)]).norm());
    }
    EXPECT_GT(moved, 1e-4);
  }
}

TEST_F(CaricatureTest, PerPartIntensityOnlyChangesThatPart) {
  CaricatureOptions options;
  options.shape = 1.0;
  options.arrangement = 1.0;
  options.part_shape[lm::Part::kMouth] = 3.0;
  options.adjust = false;
  for (const lm::Shape& face : Inputs()) {
    const Caricature c = MakeCaricature(face, space(), options);
    for (int i = 0; i < lm::kNumPoints; ++i) {
      const bool mouth = lm::Point(i).part == lm::Part::kMouth;
      const double d = (c.merged_in_canonical[i] - c.input_in_canonical[i]).norm();
      if (!mouth) {
        EXPECT_LT(d, 1e-12) << "point " << i;
      }
    }
  }
}

TEST(MagnificationFactors, SigmaRuleFollowsTheDocumentedRamp) {
  CaricatureOptions o;  // threshold 0.5 sigma, full 1.5 sigma
  Eigen::VectorXd sigma(5), r(5);
  sigma << 2.0, 1.0, 1.0, 0.5, 4.0;
  r << 0.4, -1.0, 3.0, -0.5, 0.0;  // 0.2, 1.0, 3.0, 1.0, 0 sigma
  const Eigen::VectorXd k = MagnificationFactors(r, sigma, 0.0, 3.0, o);
  EXPECT_DOUBLE_EQ(k[0], 1.0);        // below threshold: left as it is
  EXPECT_DOUBLE_EQ(k[1], 2.0);        // halfway up the ramp: 1 + 2 * 0.5
  EXPECT_DOUBLE_EQ(k[2], 3.0);        // beyond full: the whole intensity
  EXPECT_DOUBLE_EQ(k[3], 2.0);        // sign does not matter
  EXPECT_DOUBLE_EQ(k[4], 1.0);
  o.zero_below_threshold = true;
  const Eigen::VectorXd z = MagnificationFactors(r, sigma, 0.0, 3.0, o);
  EXPECT_DOUBLE_EQ(z[0], 0.0);  // the paper's literal reading
  EXPECT_DOUBLE_EQ(z[4], 0.0);
  EXPECT_DOUBLE_EQ(z[2], 3.0);
}

TEST(MagnificationFactors, ShareRuleUsesTheShareOfTheDeviation) {
  CaricatureOptions o;
  o.rule = ScoreRule::kShare;  // threshold 0.02, full 0.2
  Eigen::VectorXd sigma = Eigen::VectorXd::Ones(3), r(3);
  r << 3.0, 1.0, 0.1;  // shares 0.9, 0.1, 0.001 of |d|^2 = 10
  const Eigen::VectorXd k = MagnificationFactors(r, sigma, 10.0, 2.0, o);
  EXPECT_DOUBLE_EQ(k[0], 2.0);
  EXPECT_NEAR(k[1], 1.0 + (0.1 - 0.02) / 0.18, 1e-12);
  EXPECT_DOUBLE_EQ(k[2], 1.0);
}

TEST(CaricatureOptions, CheckRefusesNonsense) {
  CaricatureOptions o;
  o.shape = -1.0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.part_shape[lm::Part::kNose] = std::nan("");
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.sigma_full = o.sigma_threshold;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.share_threshold = 1.0;
  EXPECT_THROW(o.Check(), Error);
  EXPECT_NO_THROW(CaricatureOptions{}.Check());
}

TEST_F(CaricatureTest, BrokenFacesAreRefused) {
  lm::Shape face = Inputs()[0];
  face[40].y() = std::nan("");
  EXPECT_THROW(MakeCaricature(face, space()), Error);
  lm::Shape flat = Inputs()[0];
  flat[lm::kNoseBottom] = (flat[lm::kOuterEyeCornerLeft] + flat[lm::kOuterEyeCornerRight]) / 2;
  EXPECT_THROW(MakeCaricature(flat, space()), Error);
}

TEST_F(CaricatureTest, UniformBaselineScalesTheAlignedDeviation) {
  for (const lm::Shape& face : Inputs()) {
    EXPECT_LT(MaxDistanceIod(UniformExaggeration(face, space(), 1.0), face), 1e-9);
    const lm::Shape u2 = UniformExaggeration(face, space(), 2.0);
    const lm::Shape u3 = UniformExaggeration(face, space(), 3.0);
    // Equal steps: the deviations from the input grow linearly.
    double d2 = 0.0, d3 = 0.0;
    for (int i = 0; i < lm::kNumPoints; ++i) {
      d2 += (u2[i] - face[i]).norm();
      d3 += (u3[i] - face[i]).norm();
    }
    EXPECT_NEAR(d3, 2.0 * d2, 1e-9 * d3);
  }
}

TEST_F(CaricatureTest, DefaultCaricatureIsClearlyExaggeratedAndSound) {
  for (const lm::Shape& face : Inputs()) {
    const Caricature c = MakeCaricature(face, space());
    EXPECT_TRUE(c.adjustment.ok());
    EXPECT_TRUE(CheckConstraints(c.in_image).empty());
    // Clearly exaggerated: some point moved by at least 3 % of the IOD.
    EXPECT_GT(MaxDistanceIod(c.in_canonical, c.input_in_canonical), 0.03);
  }
}

// Face-frame y (towards the chin, IOD units) of point i.
double FaceY(const lm::Shape& s, int i) { return FaceFrame::Of(s).ToFace(s[i]).y(); }

TEST(CaricatureLips, ThinLipsExaggeratedAreNotDrawnSwapped) {
  // The generator's mean face with a large mouth with thin lips (1.35 along the corner line, 0.6
  // across it, about the mouth centre): the shipped
  // eigenspace at the command's defaults (2.5, 2) exaggerates the thinness past zero, which turns
  // the mouth contour inside out without any crossing (session 4 found it drawn so). The
  // lips_swapped constraint sees it in the merge and the adjustment keeps the lips apart.
  lm::Shape face = samples::MeanNeutralShape() * 100.0;
  const Eigen::Vector2d a = face[47], b = face[53];
  const Eigen::Vector2d along = (b - a).normalized(), across(-along.y(), along.x());
  const Eigen::Vector2d centre = 0.5 * (a + b);
  for (int k = 47; k <= 58; ++k) {
    const Eigen::Vector2d d = face[k] - centre;
    face[k] = centre + 1.35 * d.dot(along) * along + 0.6 * d.dot(across) * across;
  }
  ASSERT_TRUE(CheckConstraints(face).empty());
  const Caricature c = MakeCaricature(face, DefaultEigenspace());
  // The case is exercised: the merge has the lips swapped.
  const auto merged = CheckConstraints(c.merged_in_canonical);
  EXPECT_TRUE(std::any_of(merged.begin(), merged.end(), [](const Violation& v) {
    return v.kind == ConstraintKind::kLipsSwapped && v.part_a == lm::Part::kMouth;
  })) << "the merge no longer swaps the lips: pick a thinner mouth";
  ASSERT_TRUE(c.adjustment.ok());
  EXPECT_TRUE(CheckConstraints(c.in_image).empty());
  // Independently of the check: each lower-lip point below the upper-lip point above it.
  for (const auto& [upper, lower] : {std::pair{48, 58}, {49, 57}, {50, 56}, {51, 55}, {52, 54}}) {
    EXPECT_GT(FaceY(c.in_image, lower) - FaceY(c.in_image, upper), 0.0)
        << "points " << upper << " and " << lower;
  }
}

TEST(CaricatureReal, DefaultsOnTheLfpwShapesAreSound) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/lfpw_train_68pt");
  std::vector<lm::Shape> faces;
  for (const auto& e : std::filesystem::directory_iterator(testing::SharedDataDir() / "shapes/lfpw_train_68pt")) {
    if (e.path().extension() == ".pts") faces.push_back(lm::ReadPts(e.path()));
  }
  ASSERT_EQ(faces.size(), 811u);
  const Eigenspace space = BuildEigenspace(faces);
  int broken = 0, backed_off = 0;
  for (size_t i = 0; i < faces.size(); i += 7) {
    if (!CheckConstraints(faces[i]).empty()) continue;  // the annotation itself is broken
    const Caricature c = MakeCaricature(faces[i], space);
    if (!c.adjustment.ok()) ++broken;
    if (c.intensity_scale < 1.0) ++backed_off;
  }
  EXPECT_EQ(broken, 0);
  RecordProperty("backed_off", backed_off);
}

}  // namespace
}  // namespace expcap::caricature
