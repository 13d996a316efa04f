// Basic mouth shapes (paper 5.1) on generated faces with known mouths and on the real LFPW shapes.
#include <cmath>
#include <filesystem>
#include <optional>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "expcap/landmarks/formats.h"
#include "expcap/normalize/canonical.h"
#include "expcap/samples/synthetic.h"
#include "expcap/speech/mouth.h"
#include "test_support.h"

namespace expcap::speech {
namespace {

using landmarks::Shape;

// The generator's mean neutral face with its mouth scaled about the mouth centre: `width` along
// the corner line, `thickness` across it.
// The generator's mean neutral face at an inter-ocular distance of 100 px.
Shape BaseFace() { return samples::MeanNeutralShape() * 100.0; }

Shape FaceWithMouth(double width, double thickness) {
  Shape face = BaseFace();
  const MouthFrame f = MouthFrameOf(face);
  for (int k = 47; k <= 58; ++k) {
    const Eigen::Vector2d m = f.ToMouth(face[k]);
    face[k] = f.ToFace({m.x() * width, m.y() * thickness});
  }
  return face;
}

struct Named {
  const char* name;
  Shape face;
};
std::vector<Named> ThreeMouths() {
  return {{"small mouth, thick lips", FaceWithMouth(0.75, 1.6)},
          {"medium mouth, medium lips", FaceWithMouth(1.0, 1.0)},
          {"large mouth, thin lips", FaceWithMouth(1.35, 0.6)}};
}

MouthPopulation GeneratedPopulation() {
  std::vector<Shape> faces;
  for (int k = 0; k < 40; ++k) faces.push_back(samples::MakePerson(k, 7).neutral_in_face);
  return MouthPopulationOf(faces, "generated people 0-39");
}

TEST(ClosedMouth, QuadraticMouthIsRecoveredExactlyWithNoDeltaD) {
  Shape face = BaseFace();
  const MouthFrame f = MouthFrameOf(face);
  const double w = MeasureWidth(face);
  // Put the lips exactly on quadratics of known thickness.
  for (int k = 48; k <= 58; ++k) {
    if (k == 53) continue;
    const double s = 2 * f.ToMouth(face[k]).x() / w;
    const double y = k <= 52 ? -7.0 * (1 - s * s) : 11.0 * (1 - s * s);
    face[k] = f.ToFace({s * w / 2, y});
  }
  const ClosedMouth c = FitClosedMouth(face);
  EXPECT_NEAR(c.upper_thickness, 7.0, 1e-9);
  EXPECT_NEAR(c.lower_thickness, 11.0, 1e-9);
  EXPECT_NEAR(c.width, w, 1e-9);
  for (const auto& d : c.delta_d) EXPECT_LT(d.norm(), 1e-9);
}

TEST(ClosedMouth, ClosedShapeIsTheFaceItselfSoDeltaDKeepsTheOwnMouth) {
  for (const auto& [name, face] : ThreeMouths()) {
    const MouthModel model(face, GeneratedPopulation());
    for (Viseme v : {Viseme::kClosed, Viseme::kRest}) {
      const Shape s = model.Shape(v);
      for (int k = 0; k < landmarks::kNumPoints; ++k) {
        EXPECT_LT((s[k] - face[k]).norm(), 1e-9) << name << " point " << k;
      }
    }
  }
}

TEST(ClosedMouth, DeltaDIsAddedToEveryShape) {
  // The same face with its mouth replaced by the quadratic approximation gives shapes that differ
  // from the real face's shapes by exactly Delta-D at every mouth point, for every vowel.
  for (const auto& [name, face] : ThreeMouths()) {
    const ClosedMouth c = FitClosedMouth(face);
    Shape smooth = face;
    for (int j = 0; j < 12; ++j) smooth[47 + j] = face[47 + j] - c.frame.ToFace(c.delta_d[j]) + c.frame.origin;
    MouthOptions o;
    o.fit_to_face = false;  // the same parameters for both
    const MouthPopulation pop = GeneratedPopulation();
    const MouthModel real(face, pop, o), approx(smooth, pop, o);
    double largest = 0;
    for (const auto& d : c.delta_d) largest = std::max(largest, d.norm());
    EXPECT_GT(largest, 0.05) << name << ": the generated mouth is not quadratic, Delta-D is not 0";
    for (Viseme v : kAllVisemes) {
      for (int j = 0; j < 12; ++j) {
        const Eigen::Vector2d diff = c.frame.ToMouth(real.Shape(v)[47 + j]) - c.frame.ToMouth(approx.Shape(v)[47 + j]);
        EXPECT_LT((diff - c.delta_d[j]).norm(), 1e-6) << name << " " << VisemeName(v) << " point " << 47 + j;
      }
    }
  }
}

TEST(Classification, PiecewiseLinearMemberships) {
  auto expect = [](const Membership& m, double s, double md, double l) {
    EXPECT_NEAR(m.small, s, 1e-12);
    EXPECT_NEAR(m.medium, md, 1e-12);
    EXPECT_NEAR(m.large, l, 1e-12);
  };
  expect(Classify(0.2, 0.5, 0.1), 1, 0, 0);   // far below
  expect(Classify(0.4, 0.5, 0.1), 1, 0, 0);   // at mean - std
  expect(Classify(0.43, 0.5, 0.1), 0.7, 0.3, 0);  // the paper's Fig. 3 example
  expect(Classify(0.5, 0.5, 0.1), 0, 1, 0);
  expect(Classify(0.55, 0.5, 0.1), 0, 0.5, 0.5);
  expect(Classify(0.9, 0.5, 0.1), 0, 0, 1);
  EXPECT_THROW(Classify(0.5, 0.5, 0.0), Error);
  // Eq. 3 with mu = (0.7, 0.3, 0).
  EXPECT_NEAR(ModificationParameter({0.7, 0.3, 0}, {1.2, 1.0, 0.8}), 0.7 * 1.2 + 0.3, 1e-12);
}

TEST(Classification, ThreeMouthsFallIntoTheirClasses) {
  const MouthPopulation pop = GeneratedPopulation();
  const auto faces = ThreeMouths();
  const MouthModel small(faces[0].face, pop), medium(faces[1].face, pop), large(faces[2].face, pop);
  EXPECT_GT(small.width_membership().small, 0.99);
  EXPECT_GT(small.thickness_membership().large, 0.99);
  EXPECT_GT(large.width_membership().large, 0.99);
  EXPECT_GT(large.thickness_membership().small, 0.99);
  EXPECT_GT(medium.width_membership().medium, 0.5);
  // F follows the weights: a small mouth moves more, a large one less.
  EXPECT_GT(small.width_factor(), medium.width_factor());
  EXPECT_GT(medium.width_factor(), large.width_factor());
  EXPECT_GT(small.opening_factor(), large.opening_factor());
}

void ExpectOrdersAndLayout(const std::string& name, const Shape& face, const MouthModel& model) {
  const Shape closed = model.Shape(Viseme::kClosed);
  auto open = [&](Viseme v) { return MeasureOpening(model.Shape(v), closed); };
  auto width = [&](Viseme v) { return MeasureWidth(model.Shape(v)); };
  EXPECT_GT(open(Viseme::kA), open(Viseme::kE)) << name;
  EXPECT_GT(open(Viseme::kE), open(Viseme::kO)) << name;
  EXPECT_GT(open(Viseme::kO), open(Viseme::kI)) << name;
  EXPECT_GT(open(Viseme::kI), open(Viseme::kU)) << name;
  EXPECT_GT(open(Viseme::kU), 0) << name;
  for (Viseme wide : {Viseme::kI, Viseme::kE}) {
    for (Viseme narrow : {Viseme::kA, Viseme::kU, Viseme::kO}) EXPECT_GT(width(wide), width(narrow)) << name;
  }
  for (Viseme narrow : {Viseme::kU, Viseme::kO}) EXPECT_LT(width(narrow), width(Viseme::kA)) << name;
  EXPECT_LT(width(Viseme::kU), MeasureWidth(face)) << name;
  for (Viseme v : kAllVisemes) {
    EXPECT_EQ(MouthLayoutProblem(model.Shape(v)), "") << name << " " << VisemeName(v);
    // Only the mouth moves.
    for (int k = 0; k < 47; ++k) EXPECT_EQ(model.Shape(v)[k], face[k]);
  }
}

TEST(BasicShapes, OrdersHoldAndEveryShapeFitsForThreeMouths) {
  const MouthPopulation pop = GeneratedPopulation();
  for (const auto& [name, face] : ThreeMouths()) {
    ASSERT_EQ(MouthLayoutProblem(face), "") << name;
    ExpectOrdersAndLayout(name, face, MouthModel(face, pop));
  }
}

TEST(BasicShapes, RoundedVowelsPuckerTowardsTheCorners) {
  // The gap between the lips halfway to the corners (points 48/58 and 52/54), over the gap at
  // the centre, is smaller for u and o than for a.
  const MouthModel model(BaseFace(), GeneratedPopulation());
  const MouthFrame f = model.closed().frame;
  auto side_over_centre = [&](Viseme v) {
    const Shape s = model.Shape(v);
    const Shape c = model.Shape(Viseme::kClosed);
    auto gap = [&](const Shape& x, int up, int low) { return f.ToMouth(x[low]).y() - f.ToMouth(x[up]).y(); };
    const double side = gap(s, 48, 58) - gap(c, 48, 58) + gap(s, 52, 54) - gap(c, 52, 54);
    return side / (2 * (gap(s, 50, 56) - gap(c, 50, 56)));
  };
  EXPECT_LT(side_over_centre(Viseme::kU), side_over_centre(Viseme::kA));
  EXPECT_LT(side_over_centre(Viseme::kO), side_over_centre(Viseme::kA));
  EXPECT_LT(side_over_centre(Viseme::kO), side_over_centre(Viseme::kE));
}

TEST(BasicShapes, AShortChinScalesTheOpeningDownUntilTheMouthFits) {
  // Chin and lower jaw pulled up close under the lower lip: a full 'a' would cross the chin.
  Shape face = BaseFace();
  const double lip = face[landmarks::kLowerLipBottom].y();
  const double gap = face[landmarks::kChin].y() - lip;
  for (int k = 0; k <= 16; ++k) {
    if (face[k].y() > lip) face[k].y() = lip + (face[k].y() - lip) * 0.12;
  }
  ASSERT_EQ(MouthLayoutProblem(face), "");
  ASSERT_GT(gap, 0);
  const MouthModel model(face, GeneratedPopulation());
  EXPECT_LT(model.FitScale(Viseme::kA), 1.0);
  EXPECT_GT(model.FitScale(Viseme::kA), 0.0);
  for (Viseme v : kAllVisemes) EXPECT_EQ(MouthLayoutProblem(model.Shape(v)), "") << VisemeName(v);
  MouthOptions unfitted;
  unfitted.fit_to_face = false;
  EXPECT_NE(MouthLayoutProblem(MouthModel(face, GeneratedPopulation(), unfitted).Shape(Viseme::kA)), "");
}

TEST(Options, RefusesBadWeightsAndBases) {
  MouthOptions o;
  o.width_weights[1] = -1;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.u.pucker_opening = 1.0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.upper_share = 2;
  EXPECT_THROW(o.Check(), Error);
}

std::vector<Shape> LfpwShapes() {
  std::vector<Shape> faces;
  const auto dir = testing::SharedDataDir() / "shapes/lfpw_train_68pt";
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ".pts") faces.push_back(landmarks::ReadPts(e.path()));
  }
  return faces;
}

TEST(RealShapes, DefaultPopulationIsTheLfpwTrainingSet) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/lfpw_train_68pt");
  const MouthPopulation p = MouthPopulationOf(LfpwShapes(), "lfpw");
  const MouthPopulation& d = DefaultMouthPopulation();
  std::printf("LFPW mouths: %d, width/IOD %.5f +- %.5f, thickness/IOD %.5f +- %.5f\n", p.count,
              p.width_mean, p.width_std, p.thickness_mean, p.thickness_std);
  EXPECT_EQ(p.count, d.count);
  EXPECT_NEAR(p.width_mean, d.width_mean, 1e-4);
  EXPECT_NEAR(p.width_std, d.width_std, 1e-4);
  EXPECT_NEAR(p.thickness_mean, d.thickness_mean, 1e-4);
  EXPECT_NEAR(p.thickness_std, d.thickness_std, 1e-4);
}

TEST(RealShapes, NoSpeechShapeBreaksTheLayoutOnRealFaces) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/lfpw_train_68pt");
  int faces = 0, own_mouth_breaks = 0, fitted = 0;
  for (const Shape& face : LfpwShapes()) {
    if (!MouthLayoutProblem(face).empty()) {
      ++own_mouth_breaks;  // the annotated mouth itself (e.g. a profile view); nothing to keep
      continue;
    }
    ++faces;
    const MouthModel model(face, DefaultMouthPopulation());
    for (Viseme v : kAllVisemes) {
      ASSERT_EQ(MouthLayoutProblem(model.Shape(v)), "") << VisemeName(v);
      if (model.FitScale(v) < 1) ++fitted;
    }
  }
  std::printf("%d faces, %d whose annotated mouth breaks the layout itself, %d shapes scaled to fit\n",
              faces, own_mouth_breaks, fitted);
  EXPECT_GT(faces, 700);
}

// Caricatures of the real faces at intensity k: every point's difference from the population mean,
// in the normalisation triangle's canonical frame, multiplied by k (eq. 2 with every k_j = k and
// all components kept), mapped back to the image. A stand-in for caricature::MakeCaricature.
std::vector<Shape> Exaggerated(const std::vector<Shape>& faces, double k) {
  std::vector<Shape> canonical;
  Shape mean = Shape::Zero();
  for (const Shape& f : faces) {
    canonical.push_back(landmarks::Apply(normalize::TriangleCanonicalFromImage(f), f));
    mean = mean + canonical.back() * (1.0 / static_cast<double>(faces.size()));
  }
  std::vector<Shape> out;
  for (size_t i = 0; i < faces.size(); ++i) {
    const Shape c = mean + (canonical[i] - mean) * k;
    out.push_back(landmarks::Apply(landmarks::Inverse(normalize::TriangleCanonicalFromImage(faces[i])), c));
  }
  return out;
}

TEST(RealShapes, NoSpeechShapeBreaksTheLayoutOnRealFacesAsCaricaturesAt1To3x) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/lfpw_train_68pt");
  const std::vector<Shape> faces = LfpwShapes();
  for (double k : {1.0, 1.5, 2.0, 2.5, 3.0}) {
    const std::vector<Shape> caricatures = Exaggerated(faces, k);
    // 5.1 (1): the population is the caricatures at the same intensity.
    const MouthPopulation pop = MouthPopulationOf(caricatures, "LFPW exaggerated");
    int spoken = 0, own_breaks = 0, fitted = 0, order_breaks = 0;
    for (const Shape& face : caricatures) {
      std::optional<MouthModel> built;
      try {
        if (MouthLayoutProblem(face).empty()) built.emplace(face, pop);
      } catch (const Error&) {
        // a mouth point far beyond the corners: a degenerate (profile) mouth, exaggerated
      }
      if (!built) {
        ++own_breaks;  // the caricature itself breaks it (the caricature's constraints fix that)
        continue;
      }
      ++spoken;
      const MouthModel& model = *built;
      for (Viseme v : kAllVisemes) {
        ASSERT_EQ(MouthLayoutProblem(model.Shape(v)), "") << "k " << k << " " << VisemeName(v);
        if (model.FitScale(v) < 1) ++fitted;
      }
      const Shape closed = model.Shape(Viseme::kClosed);
      auto open = [&](Viseme v) { return MeasureOpening(model.Shape(v), closed); };
      if (!(open(Viseme::kA) > open(Viseme::kE) && open(Viseme::kE) > open(Viseme::kO) &&
            open(Viseme::kO) > open(Viseme::kI) && open(Viseme::kI) > open(Viseme::kU))) {
        ++order_breaks;  // only where the fit to the face scaled a shape down
      }
    }
    std::printf("k %.1f: population width/IOD %.3f +- %.3f, thickness/IOD %.3f +- %.3f; %d caricatures "
                "spoken, %d break the layout themselves, %d of %d shapes scaled to fit, %d with the "
                "opening order changed by the fit\n",
                k, pop.width_mean, pop.width_std, pop.thickness_mean, pop.thickness_std, spoken, own_breaks,
                fitted, 7 * spoken, order_breaks);
    // Exaggerating the whole face (head pose included) breaks many faces at 2-3x; enough remain.
    EXPECT_GT(spoken, 200) << k;
    EXPECT_LE(order_breaks, fitted) << k;
  }
}

}  // namespace
}  // namespace expcap::speech
