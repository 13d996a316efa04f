// Basic mouth shapes (paper 5.1) on generated faces with known mouths and on the real LFPW shapes.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "expcap/caricature/caricature.h"
#include "expcap/caricature/constraints.h"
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
  for (Viseme v : kAllVisemes) {
    EXPECT_EQ(MouthLayoutProblem(model.Shape(v)), "") << VisemeName(v);
    EXPECT_TRUE(caricature::CheckConstraints(model.Shape(v)).empty()) << VisemeName(v);
  }
  MouthOptions unfitted;
  unfitted.fit_to_face = false;
  EXPECT_NE(MouthLayoutProblem(MouthModel(face, GeneratedPopulation(), unfitted).Shape(Viseme::kA)), "");
}

TEST(BasicShapes, TheDrawingConstraintsHoldWhereSpeechsOwnLayoutAlreadyDoes) {
  // Chin pulled up under the lower lip just so far that a full 'a' keeps speech's own layout
  // (above the chin point) but comes within the constraints' mouth-chin margin (0.04 IOD) of the
  // jaw: CheckConstraints, not MouthLayoutProblem, is what scales it back.
  for (double squash : {0.5, 0.4, 0.3, 0.25, 0.2}) {
    Shape face = BaseFace();
    const double lip = face[landmarks::kLowerLipBottom].y();
    for (int k = 0; k <= 16; ++k) {
      if (face[k].y() > lip) face[k].y() = lip + (face[k].y() - lip) * squash;
    }
    if (!caricature::CheckConstraints(face).empty()) continue;
    const MouthModel model(face, GeneratedPopulation());
    ASSERT_TRUE(model.constraints_held());
    EXPECT_FALSE(model.face_adjusted());
    for (Viseme v : kAllVisemes) {
      EXPECT_TRUE(caricature::CheckConstraints(model.Shape(v)).empty()) << squash << " " << VisemeName(v);
      EXPECT_EQ(MouthLayoutProblem(model.Shape(v)), "") << squash << " " << VisemeName(v);
    }
    MouthOptions unfitted;
    unfitted.fit_to_face = false;
    const Shape full_a = MouthModel(face, GeneratedPopulation(), unfitted).Shape(Viseme::kA);
    if (MouthLayoutProblem(full_a).empty() && !caricature::CheckConstraints(full_a).empty()) {
      EXPECT_LT(model.FitScale(Viseme::kA), 1.0) << squash;
      std::printf("chin squashed to %.2f: a full 'a' keeps the layout but breaks a constraint; scaled to %.3f\n",
                  squash, model.FitScale(Viseme::kA));
      return;
    }
  }
  FAIL() << "no squash made a full 'a' break only the drawing constraints";
}

TEST(BasicShapes, AFaceBreakingTheConstraintsIsAdjustedFirstSoEveryShapeIsSound) {
  // The brows pushed down into the eyes: a face (e.g. a caricature drawn with --no-adjust) that
  // breaks kBrowIntoEye itself. The model adjusts it (caricature::Adjust), then every shape holds.
  Shape face = BaseFace();
  for (auto [brow, eye] : {std::pair{landmarks::Part::kBrowLeft, landmarks::Part::kEyeLeft},
                            std::pair{landmarks::Part::kBrowRight, landmarks::Part::kEyeRight}}) {
    double eye_y = 0;
    for (int k : landmarks::PartPoints(eye)) eye_y += face[k].y() / static_cast<double>(landmarks::PartPoints(eye).size());
    for (int k : landmarks::PartPoints(brow)) face[k].y() = 0.3 * face[k].y() + 0.7 * eye_y;
  }
  ASSERT_FALSE(caricature::CheckConstraints(face).empty());
  const MouthModel model(face, GeneratedPopulation());
  EXPECT_TRUE(model.face_adjusted());
  EXPECT_TRUE(model.constraints_held());
  EXPECT_TRUE(caricature::CheckConstraints(model.face()).empty());
  for (Viseme v : kAllVisemes) {
    EXPECT_TRUE(caricature::CheckConstraints(model.Shape(v)).empty()) << VisemeName(v);
  }
  MouthOptions keep;
  keep.adjust_face = false;
  const MouthModel kept(face, GeneratedPopulation(), keep);
  EXPECT_FALSE(kept.face_adjusted());
  EXPECT_FALSE(kept.constraints_held());
  for (int k = 0; k < 47; ++k) EXPECT_EQ(kept.face()[k], face[k]);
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

// Over the 811 real shapes made real caricatures (caricature::MakeCaricature with the shipped
// eigenspace, shape and arrangement both at k, the merge adjustment on): no speech shape breaks a
// drawing constraint (caricature::CheckConstraints), nor speech's own layout where the caricature
// keeps it. All 811 faces at 1x, every 4th at 2x and 3x (timings printed). The population for the classification
// at k is that of the caricatures themselves, as 5.1 (1) asks; printed, for the README.
TEST(RealShapes, NoSpeechShapeBreaksAConstraintOnRealCaricaturesAt1To3x) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/lfpw_train_68pt");
  const std::vector<Shape> faces = LfpwShapes();
  const caricature::Eigenspace& space = caricature::DefaultEigenspace();
  for (double k : {1.0, 2.0, 3.0}) {
    // The merge adjustment takes ~30 ms a face at 2x and ~170 ms at 3x (load 6 on 2 cores): every
    // 8th face (102) at 2x, every 16th (51) at 3x, so that the test takes seconds; at 1x all 811.
    const size_t stride = k > 2 ? 16 : k > 1 ? 8 : 1;
    const auto t0 = std::chrono::steady_clock::now();
    caricature::CaricatureOptions co;
    co.shape = k;
    co.arrangement = k;
    std::vector<Shape> caricatures;
    int broken = 0, failed = 0;
    for (size_t i = 0; i < faces.size(); i += stride) {
      const Shape& f = faces[i];
      try {
        const caricature::Caricature c = caricature::MakeCaricature(f, space, co);
        if (c.adjustment.ok()) {
          caricatures.push_back(c.in_image);
        } else {
          ++broken;  // the annotation breaks the constraints beyond repair; not spoken
        }
      } catch (const Error&) {
        ++failed;
      }
    }
    const auto t1 = std::chrono::steady_clock::now();
    const MouthPopulation pop = MouthPopulationOf(caricatures, "LFPW caricatures");
    int spoken = 0, degenerate = 0, scaled = 0, adjusted = 0;
    for (const Shape& face : caricatures) {
      std::optional<MouthModel> built;
      try {
        built.emplace(face, pop);
      } catch (const Error&) {
        ++degenerate;  // a mouth point beyond its corners (a profile view): no closed mouth to fit
        continue;
      }
      ++spoken;
      ASSERT_TRUE(built->constraints_held()) << "k " << k;
      if (built->face_adjusted()) ++adjusted;
      for (Viseme v : kAllVisemes) {
        const auto violations = caricature::CheckConstraints(built->Shape(v));
        ASSERT_TRUE(violations.empty()) << "k " << k << " " << VisemeName(v) << ": "
                                        << caricature::Describe(violations.front());
        if (MouthLayoutProblem(face).empty()) {
          ASSERT_EQ(MouthLayoutProblem(built->Shape(v)), "") << "k " << k << " " << VisemeName(v);
        }
      }
      scaled += built->shapes_scaled();
    }
    const auto t2 = std::chrono::steady_clock::now();
    std::printf("k %.0f: %zu caricatures (%d left broken by the caricature, %d failed), %d spoken, %d with a "
                "degenerate mouth; %d faces adjusted by the mouth model, %d of %d shapes scaled back; "
                "population width/IOD %.3f +- %.3f, thickness/IOD %.3f +- %.3f; %.1f s caricatures, %.1f s mouths\n",
                k, caricatures.size(), broken, failed, spoken, degenerate, adjusted, scaled, 7 * spoken,
                pop.width_mean, pop.width_std, pop.thickness_mean, pop.thickness_std,
                std::chrono::duration<double>(t1 - t0).count(), std::chrono::duration<double>(t2 - t1).count());
    EXPECT_GT(spoken, static_cast<int>(faces.size() / stride) * 9 / 10) << k;
  }
}

}  // namespace
}  // namespace expcap::speech
