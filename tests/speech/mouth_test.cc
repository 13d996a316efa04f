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
#include "expcap/speech/population.h"
#include "expcap/speech/speak.h"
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

// What must be shown (issue 10): three CARICATURES with small, medium and large mouths and thick,
// medium and thin lips (the generated mouths above put through MakeCaricature with the shipped
// eigenspace at the default intensities, classified against the shipped population at those
// intensities): their six shapes keep each caricature's own mouth (Delta-D), follow the orders
// of opening and width, and break no constraint. The sheet is Fig. 4/5; with EXPCAP_FIGURE_DIR
// set it is written there (speech/doc/mouth_shapes.png, the README figure).
TEST(BasicShapes, ThreeCaricaturesKeepTheirMouthsFollowTheOrdersAndBreakNoConstraint) {
  const caricature::CaricatureOptions co;  // the caricature command's defaults (2.5, 2)
  const MouthPopulation pop = PopulationAt(DefaultMouthPopulationTable(), co.shape, co.arrangement);
  std::vector<MouthModel> models;
  std::vector<std::string> names;
  const char* short_names[] = {"small, thick", "medium", "large, thin"};  // width, lips
  int index = 0;
  // Milder than ThreeMouths(): the caricature exaggerates the mouth's difference from the mean
  // further (2.5x), and thin lips 0.6 would be drawn crossed.
  const std::vector<Named> three = {{"small mouth, thick lips", FaceWithMouth(0.86, 1.32)},
                                    {"medium mouth, medium lips", FaceWithMouth(1.0, 1.0)},
                                    {"large mouth, thin lips", FaceWithMouth(1.12, 0.82)}};
  for (const auto& [name, face] : three) {
    const caricature::Caricature c = caricature::MakeCaricature(face, caricature::DefaultEigenspace(), co);
    ASSERT_TRUE(c.adjustment.ok()) << name;
    ASSERT_EQ(c.intensity_scale, 1.0) << name;
    const Shape& car = c.in_image;
    models.emplace_back(car, pop);
    const MouthModel& model = models.back();
    names.push_back(short_names[index++]);
    ASSERT_FALSE(model.face_adjusted()) << name;
    // The caricature's own mouth, exactly: the closed shape is the caricature.
    for (int k = 0; k < landmarks::kNumPoints; ++k) {
      EXPECT_LT((model.Shape(Viseme::kClosed)[k] - car[k]).norm(), 1e-9) << name << " point " << k;
    }
    // Delta-D is added to every shape: against the same caricature with its mouth replaced by the
    // quadratic approximation, every shape differs by Delta-D exactly (no fitting: same parameters).
    const ClosedMouth cm = FitClosedMouth(car);
    Shape smooth = car;
    for (int j = 0; j < 12; ++j) smooth[47 + j] = car[47 + j] - cm.frame.ToFace(cm.delta_d[j]) + cm.frame.origin;
    MouthOptions o;
    o.fit_to_face = false;
    const MouthModel real(car, pop, o), approx(smooth, pop, o);
    for (Viseme v : kAllVisemes) {
      for (int j = 0; j < 12; ++j) {
        const Eigen::Vector2d diff = cm.frame.ToMouth(real.Shape(v)[47 + j]) - cm.frame.ToMouth(approx.Shape(v)[47 + j]);
        EXPECT_LT((diff - cm.delta_d[j]).norm(), 1e-6) << name << " " << VisemeName(v) << " point " << 47 + j;
      }
    }
    ExpectOrdersAndLayout(name, car, model);
    for (Viseme v : kAllVisemes) {
      const auto violations = caricature::CheckConstraints(model.Shape(v));
      EXPECT_TRUE(violations.empty()) << name << " " << VisemeName(v) << ": "
                                      << (violations.empty() ? "" : caricature::Describe(violations.front()));
    }
    std::printf("%s caricature: width/IOD %.3f, thickness/IOD %.3f; F width %.2f, opening %.2f, thickness %.2f; "
                "a opens %.2f W0; %d of 7 shapes scaled back\n",
                name, model.closed().width / car.InterOcularDistance(),
                model.closed().thickness() / car.InterOcularDistance(), model.width_factor(), model.opening_factor(),
                model.thickness_factor(), MeasureOpening(model.Shape(Viseme::kA), car) / model.closed().width,
                model.shapes_scaled());
  }
  // The classes against the caricatures' own population (shape 2.5, arrangement 2).
  EXPECT_GT(models[0].width_membership().small, 0.5);
  EXPECT_GT(models[0].thickness_membership().large, 0.5);
  EXPECT_GT(models[2].width_membership().large, 0.5);
  EXPECT_GT(models[2].thickness_membership().small, 0.5);
  EXPECT_GT(models[1].width_membership().medium, 0.5);
  EXPECT_GT(models[0].width_factor(), models[2].width_factor());
  testing::TempDir dir;
  const char* figures = std::getenv("EXPCAP_FIGURE_DIR");
  const std::filesystem::path sheet =
      figures != nullptr && *figures != 0 ? std::filesystem::path(figures) / "mouth_shapes.png" : dir / "sheet.png";
  std::vector<std::pair<const MouthModel*, std::string>> rows;
  for (size_t k = 0; k < models.size(); ++k) rows.push_back({&models[k], names[k]});
  WriteMouthSheets(rows, sheet,
                   "Caricatures (shape 2.5, arrangement 2) of three mouths and their six shapes (open, wide: over W0)",
                   170);
  EXPECT_GT(std::filesystem::file_size(sheet), 1000u);
}

// A generated face as the 68 iBUG points, the inner lips on the seam between the outer lips (a
// closed mouth), then the lower lip (outer and inner) lowered by `gap` face units.
std::vector<Eigen::Vector2d> Ibug68WithGap(double gap, double* lips) {
  const Shape face = BaseFace();
  std::vector<Eigen::Vector2d> p(68);
  for (int i = 0; i < 28; ++i) p[static_cast<size_t>(i)] = face[i];
  p[28] = 0.5 * (face[27] + face[28]);
  for (int i = 29; i < 60; ++i) p[static_cast<size_t>(i)] = face[i - 1];
  const MouthFrame f = MouthFrameOf(face);
  // iBUG outer upper 49..53 (50, 51, 52 in the middle), lower 55..59 (58, 57, 56 facing them).
  p[60] = p[48];
  p[64] = p[54];
  const std::array<std::pair<int, int>, 3> facing = {std::pair{50, 58}, std::pair{51, 57}, std::pair{52, 56}};
  const std::array<std::pair<int, int>, 3> inner = {std::pair{61, 67}, std::pair{62, 66}, std::pair{63, 65}};
  for (size_t k = 0; k < 3; ++k) {
    const Eigen::Vector2d seam = 0.5 * (p[static_cast<size_t>(facing[k].first)] + p[static_cast<size_t>(facing[k].second)]);
    p[static_cast<size_t>(inner[k].first)] = seam;
    p[static_cast<size_t>(inner[k].second)] = seam;
  }
  *lips = f.ToMouth(p[57]).y() - f.ToMouth(p[51]).y();
  for (int i : {55, 56, 57, 58, 59, 65, 66, 67}) p[static_cast<size_t>(i)] += gap * f.y_axis;
  return p;
}

TEST(OpenMouth, TheInnerLipGapOverTheLipsThicknessIsMeasured) {
  for (double ratio : {0.0, 0.2, 0.45, 0.55, 1.0, 2.0}) {
    double lips = 0;
    Ibug68WithGap(0, &lips);
    const auto p = Ibug68WithGap(ratio * lips, &lips);
    const OpenMouthCheck c = CheckOpenMouth68(p);
    EXPECT_TRUE(c.inner_lips);
    EXPECT_NEAR(c.value, ratio, 1e-9);
    EXPECT_EQ(c.open, ratio > kOpenMouthGapRatio) << ratio;
  }
  // The 59 points of the closed face are the generated face itself.
  double lips = 0;
  const Shape mapped = landmarks::ShapeFromIbug68(Ibug68WithGap(0, &lips));
  for (int k = 0; k < landmarks::kNumPoints; ++k) EXPECT_LT((mapped[k] - BaseFace()[k]).norm(), 1e-12);
  EXPECT_FALSE(CheckOpenMouthOuter(mapped).open);
  EXPECT_THROW(CheckOpenMouth68(std::vector<Eigen::Vector2d>(59, Eigen::Vector2d::Zero())), Error);
}

TEST(OpenMouth, TheOuterContourCheckFlagsATallMouth) {
  // Outer lips opened to a height of 0.8 of the width: flagged; the relaxed mouth is not.
  double lips = 0;
  Ibug68WithGap(0, &lips);
  const Shape face = BaseFace();
  const double width = MeasureWidth(face);
  EXPECT_FALSE(CheckOpenMouthOuter(face).open);
  const Shape open = landmarks::ShapeFromIbug68(Ibug68WithGap(0.8 * width - lips, &lips));
  const OpenMouthCheck c = CheckOpenMouthOuter(open);
  EXPECT_FALSE(c.inner_lips);
  EXPECT_NEAR(c.value, 0.8, 1e-6);
  EXPECT_TRUE(c.open);
}

// On the real annotations, whose inner lips say whether the mouth is open: how often the outer
// contour's check (all a 59-point face has) is wrong. A mouth counted closed here has the inner
// lips apart by at most a quarter of their thickness.
TEST(RealShapes, OpenMouthsOfLfpwAndTheOuterContoursFalseAlarms) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/lfpw_train_68pt");
  const auto dir = testing::SharedDataDir() / "shapes/lfpw_train_68pt";
  int open = 0, closed = 0, found = 0, false_alarms = 0, total = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".pts") continue;
    const auto raw = landmarks::ReadPtsRaw(e.path());
    const OpenMouthCheck inner = CheckOpenMouth68(raw);
    const OpenMouthCheck outer = CheckOpenMouthOuter(landmarks::ShapeFromIbug68(raw));
    ++total;
    if (inner.open) {
      ++open;
      found += outer.open ? 1 : 0;
    } else if (inner.value <= 0.25) {
      ++closed;
      false_alarms += outer.open ? 1 : 0;
    }
  }
  EXPECT_TRUE(CheckOpenMouth68(landmarks::ReadPtsRaw(dir / "image_0001.pts")).open)
      << "LFPW image_0001, an open smile";
  std::printf("%d LFPW faces: %d open (inner-lip gap > %.2f of the lips' thickness); the outer contour (height/width > "
              "%.2f) finds %d of them and flags %d of the %d closed ones\n",
              total, open, kOpenMouthGapRatio, kOpenMouthOuterAspect, found, false_alarms, closed);
  EXPECT_EQ(total, 811);
  EXPECT_GT(open, 100);
  EXPECT_LT(false_alarms, closed / 50) << "the outer check should rarely flag a closed mouth";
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

// Over the 811 real shapes as real caricatures at 1x-3x: tests/speech/population_test.cc
// (RealCaricatures), with the population `expcap speak` uses at each intensity.

}  // namespace
}  // namespace expcap::speech
