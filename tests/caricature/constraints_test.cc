// Tests of the merge constraints (caricature/constraints.h): each kind detected on a hand-made
// violation of a sound face and not on the sound face; Adjust leaves a sound shape bit-exact,
// cures violations with small moves, and is invariant to similarity transforms; the real
// annotated faces (shared/data) as ground truth for "sound".
#include "expcap/caricature/constraints.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "expcap/base/error.h"
#include "expcap/landmarks/formats.h"
#include "expcap/landmarks/shape_checks.h"
#include "test_support.h"

namespace expcap::caricature {
namespace {

using landmarks::Part;
using landmarks::Shape;

// A plausible frontal face in image pixels (y down), IOD 100 px: a stylised iBUG mean face.
Shape SoundFace() {
  Shape s;
  const double c = 200;  // face centre x
  // Jaw: from (105, 170) down round the chin (200, 330) up to (295, 170).
  for (int i = 0; i <= 16; ++i) {
    const double a = M_PI * i / 16.0;  // 0 .. pi
    s[i] = {c - 95 * std::cos(a), 170 + 160 * std::sin(a)};
  }
  // Brows (y 130..120), eyes (y 160), nose, mouth.
  const double brow_x[5] = {-85, -70, -55, -40, -25};
  const double brow_y[5] = {135, 125, 122, 124, 130};
  for (int k = 0; k < 5; ++k) {
    s[17 + k] = {c + brow_x[k], brow_y[k]};
    s[26 - k] = {c - brow_x[k], brow_y[k]};
  }
  s[27] = {c, 160};
  s[28] = {c, 185};
  s[29] = {c, 210};
  s[30] = {c - 20, 222};
  s[31] = {c - 10, 226};
  s[32] = {c, 228};
  s[33] = {c + 10, 226};
  s[34] = {c + 20, 222};
  // Eyes: outer corner at +-50 (IOD 100), inner at +-18.
  auto eye = [&](int first, double outer, double inner) {
    const double mid = 0.5 * (outer + inner), half = 0.5 * (inner - outer);
    s[first] = {c + outer, 160};
    s[first + 1] = {c + mid - half / 3, 152};
    s[first + 2] = {c + mid + half / 3, 152};
    s[first + 3] = {c + inner, 160};
    s[first + 4] = {c + mid + half / 3, 167};
    s[first + 5] = {c + mid - half / 3, 167};
  };
  eye(35, -50, -18);
  // The right eye runs inner corner (41) to outer (44): mirror order.
  s[41] = {c + 18, 160};
  s[42] = {c + 29, 152};
  s[43] = {c + 40, 152};
  s[44] = {c + 50, 160};
  s[45] = {c + 40, 167};
  s[46] = {c + 29, 167};
  // Mouth: corners at +-32, y 262; upper lip top 250; lower lip bottom 280.
  const double up_x[7] = {-32, -22, -10, 0, 10, 22, 32};
  const double up_y[7] = {262, 254, 250, 252, 250, 254, 262};
  for (int k = 0; k < 7; ++k) s[47 + k] = {c + up_x[k], up_y[k]};
  const double lo_x[5] = {22, 10, 0, -10, -22};
  const double lo_y[5] = {272, 278, 280, 278, 272};
  for (int k = 0; k < 5; ++k) s[54 + k] = {c + lo_x[k], lo_y[k]};
  return s;
}

bool HasKind(const std::vector<Violation>& v, ConstraintKind kind) {
  return std::any_of(v.begin(), v.end(), [&](const Violation& x) { return x.kind == kind; });
}

bool HasPoint(const std::vector<Violation>& v, ConstraintKind kind, int point) {
  return std::any_of(v.begin(), v.end(), [&](const Violation& x) {
    return x.kind == kind && std::find(x.points.begin(), x.points.end(), point) != x.points.end();
  });
}

std::string Dump(const std::vector<Violation>& v) {
  std::string s;
  for (const auto& x : v) s += "[" + Describe(x) + "] ";
  return s;
}

Shape Moved(Shape s, std::initializer_list<int> points, Eigen::Vector2d by) {
  for (int i : points) s[i] += by;
  return s;
}

// A random proper or mirrored similarity.
landmarks::Affine2d RandomSimilarity(std::mt19937& rng, bool mirror) {
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), scale(0.01, 20), shift(-1e3, 1e3);
  const double a = angle(rng), k = scale(rng);
  landmarks::Affine2d t;
  t << k * std::cos(a), -k * std::sin(a), shift(rng), k * std::sin(a), k * std::cos(a), shift(rng);
  if (mirror) t.col(0) = -t.col(0);
  return t;
}

TEST(Constraints, SoundFaceHasNone) {
  const Shape s = SoundFace();
  EXPECT_TRUE(landmarks::FindContourCrossings(s).empty());
  const auto v = CheckConstraints(s);
  EXPECT_TRUE(v.empty()) << Dump(v);
}

struct Case {
  const char* name;
  ConstraintKind kind;
  int point;  // a point the violation must name
  Shape shape;
};

std::vector<Case> ViolatingCases() {
  const Shape s = SoundFace();
  std::vector<Case> cases;
  // Upper lip raised to the nose base (228): the upper-lip top and its neighbours at 226.
  cases.push_back({"mouth into nose", ConstraintKind::kMouthIntoNose, 50,
                   Moved(s, {49, 50, 51}, {0, -24})});
  // Lower lip pulled down onto the chin (jaw at about 325-330 there).
  cases.push_back({"mouth into chin", ConstraintKind::kMouthIntoChin, 56,
                   Moved(s, {55, 56, 57}, {0, 48})});
  // A mouth corner out past the cheek.
  cases.push_back({"lips over jaw", ConstraintKind::kLipsOverJaw, 53, Moved(s, {53}, {70, 0})});
  // A brow's middle down onto its eye's upper lid (152).
  cases.push_back({"brow into eye", ConstraintKind::kBrowIntoEye, 21,
                   Moved(s, {17, 18, 19, 20, 21}, {0, 25})});
  // The image-right eye slid left up to the other one.
  {
    Shape t = s;
    for (int i : landmarks::PartPoints(Part::kEyeRight)) t[i] += Eigen::Vector2d(-30, 0);
    cases.push_back({"eyes overlap", ConstraintKind::kEyesOverlap, 41, t});
  }
  // The nose bridge moved over the image-left eye, past its centre.
  cases.push_back({"eye into nose", ConstraintKind::kEyeIntoNose, 27, Moved(s, {27, 28}, {-40, 0})});
  // The nose wing out past the jaw.
  cases.push_back({"nose outside face", ConstraintKind::kOutsideFace, 34,
                   Moved(s, {34}, {90, 20})});
  // One upper-lid point pushed below the lower lid: the eye contour crosses itself.
  cases.push_back({"eye self-crossing", ConstraintKind::kSelfCrossing, 36, Moved(s, {36}, {0, 20})});
  // A thin lower lip raised above the upper lip (a thin lip exaggerated past zero thickness): the
  // mouth contour is turned inside out without crossing itself.
  cases.push_back({"lips swapped", ConstraintKind::kLipsSwapped, 56,
                   Moved(s, {54, 55, 56, 57, 58}, {0, -32})});
  // The brows' inner ends crossing over each other.
  cases.push_back({"brows cross", ConstraintKind::kPartsCross, 21,
                   Moved(s, {21}, {60, 0})});
  // A point not finite.
  {
    Shape t = s;
    t[12].x() = std::numeric_limits<double>::quiet_NaN();
    cases.push_back({"non-finite", ConstraintKind::kNonFinite, 12, t});
  }
  return cases;
}

TEST(Constraints, EachKindDetectedWithItsPoints) {
  for (const Case& c : ViolatingCases()) {
    const auto v = CheckConstraints(c.shape);
    EXPECT_TRUE(HasPoint(v, c.kind, c.point))
        << c.name << ": expected " << ConstraintName(c.kind) << " naming point " << c.point
        << ", got " << Dump(v);
    for (const auto& x : v) {
      // A crossing may be a touch (depth 0); every other violation misses by something.
      const bool crossing =
          x.kind == ConstraintKind::kSelfCrossing || x.kind == ConstraintKind::kPartsCross;
      EXPECT_TRUE(crossing ? x.amount_iod >= 0 : x.amount_iod > 0) << c.name << ": " << Describe(x);
    }
  }
}

TEST(Constraints, DetectionIsInvariantToSimilarities) {
  std::mt19937 rng(7);
  for (const Case& c : ViolatingCases()) {
    if (c.kind == ConstraintKind::kNonFinite) continue;
    const auto v0 = CheckConstraints(c.shape);
    for (int trial = 0; trial < 20; ++trial) {
      const auto t = RandomSimilarity(rng, trial % 2 == 1);
      const auto v1 = CheckConstraints(landmarks::Apply(t, c.shape));
      ASSERT_EQ(v0.size(), v1.size()) << c.name << ": " << Dump(v0) << " vs " << Dump(v1);
      for (size_t k = 0; k < v0.size(); ++k) {
        EXPECT_EQ(v0[k].kind, v1[k].kind) << c.name;
        EXPECT_EQ(v0[k].points, v1[k].points) << c.name;
        EXPECT_NEAR(v0[k].amount_iod, v1[k].amount_iod, 1e-9) << c.name;
      }
    }
  }
}

TEST(Constraints, MarginsScaleWithTheFace) {
  // Brow lowered to between 0.01 and 0.03 IOD above its lid (the lid point 37 comes closest):
  // violates the default 0.03 margin, not a 0.01 one, at every face size.
  for (double size : {0.01, 1.0, 300.0}) {
    const Shape s = landmarks::Apply(landmarks::Affine2d{{size, 0, 0}, {0, size, 0}},
                                     Moved(SoundFace(), {17, 18, 19, 20, 21}, {0, 22}));
    const double gap = SmallestGaps(s)[static_cast<size_t>(ConstraintKind::kBrowIntoEye)];
    ASSERT_GT(gap, 0.01);
    ASSERT_LT(gap, 0.03);
    ConstraintOptions loose;
    loose.brow_eye_margin = 0.01;
    EXPECT_FALSE(HasKind(CheckConstraints(s, loose), ConstraintKind::kBrowIntoEye));
    const auto v = CheckConstraints(s);
    ASSERT_TRUE(HasKind(v, ConstraintKind::kBrowIntoEye)) << Dump(v);
    for (const auto& x : v) {
      if (x.kind == ConstraintKind::kBrowIntoEye) {
        EXPECT_NEAR(x.amount_iod, 0.03 - gap, 1e-9);
        EXPECT_EQ(x.points, (std::vector<int>{21, 37}));  // 21 misses by less
      }
    }
  }
}

TEST(Constraints, OptionsAreChecked) {
  ConstraintOptions o;
  o.jaw_margin = -0.1;
  EXPECT_THROW(CheckConstraints(SoundFace(), o), Error);
  AdjustOptions a;
  a.penalty_growth = 1.0;
  EXPECT_THROW(Adjust(SoundFace(), a), Error);
}

TEST(Adjust, SoundShapeUnchangedBitExact) {
  const Shape s = SoundFace();
  const AdjustResult r = Adjust(s);
  EXPECT_TRUE(r.ok());
  EXPECT_TRUE(r.before.empty());
  EXPECT_EQ(r.rounds, 0);
  EXPECT_EQ(r.max_displacement_iod, 0.0);
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    EXPECT_EQ(r.shape[i].x(), s[i].x());
    EXPECT_EQ(r.shape[i].y(), s[i].y());
  }
}

TEST(Adjust, CuresEachKindWithSmallMoves) {
  for (const Case& c : ViolatingCases()) {
    const AdjustResult r = Adjust(c.shape);
    if (c.kind == ConstraintKind::kNonFinite) {
      EXPECT_FALSE(r.ok());
      EXPECT_TRUE(HasKind(r.after, ConstraintKind::kNonFinite));
      EXPECT_THROW(AdjustOrThrow(c.shape), Error);
      continue;
    }
    EXPECT_FALSE(r.before.empty()) << c.name;
    EXPECT_TRUE(r.ok()) << c.name << ": left " << Dump(r.after);
    EXPECT_TRUE(CheckConstraints(r.shape).empty()) << c.name;
    // Never more than the violation needs by far: the worst violation here is under 0.9 IOD.
    double worst = 0;
    for (const auto& x : r.before) worst = std::max(worst, x.amount_iod);
    EXPECT_LT(r.max_displacement_iod, worst + 0.1) << c.name;
    EXPECT_GT(r.max_displacement_iod, 0) << c.name;
  }
}

TEST(Adjust, PointsFarFromTheViolationStayPut) {
  // A brow into its eye: the jaw, the mouth and the other brow and eye do not move.
  const Shape s = Moved(SoundFace(), {17, 18, 19, 20, 21}, {0, 25});
  const AdjustResult r = Adjust(s);
  ASSERT_TRUE(r.ok()) << Dump(r.after);
  for (Part part : {Part::kJaw, Part::kMouth, Part::kBrowRight, Part::kEyeRight}) {
    for (int i : landmarks::PartPoints(part)) {
      EXPECT_EQ(r.shape[i], s[i]) << "point " << i;
    }
  }
  // The brow and the eye keep their shapes: their edges change by much less than the move.
  double move = 0, bend = 0;
  for (Part part : {Part::kBrowLeft, Part::kEyeLeft}) {
    const auto pts = landmarks::PartPoints(part);
    for (size_t k = 0; k < pts.size(); ++k) {
      move = std::max(move, (r.shape[pts[k]] - s[pts[k]]).norm());
      if (k + 1 < pts.size()) {
        const Eigen::Vector2d e0 = s[pts[k + 1]] - s[pts[k]];
        const Eigen::Vector2d e1 = r.shape[pts[k + 1]] - r.shape[pts[k]];
        bend = std::max(bend, (e1 - e0).norm());
      }
    }
  }
  EXPECT_GT(move, 0);
  EXPECT_LT(bend, 0.5 * move) << "bend " << bend << " px, move " << move << " px";
}

TEST(Adjust, InvariantToSimilarities) {
  std::mt19937 rng(11);
  for (const Case& c : ViolatingCases()) {
    if (c.kind == ConstraintKind::kNonFinite) continue;
    const AdjustResult r0 = Adjust(c.shape);
    for (int trial = 0; trial < 6; ++trial) {
      const auto t = RandomSimilarity(rng, trial % 2 == 1);
      const AdjustResult r1 = Adjust(landmarks::Apply(t, c.shape));
      EXPECT_TRUE(r1.ok()) << c.name;
      EXPECT_NEAR(r0.max_displacement_iod, r1.max_displacement_iod, 1e-6) << c.name;
      const Shape back = landmarks::Apply(landmarks::Inverse(t), r1.shape);
      EXPECT_LT(landmarks::NormalizedMeanError(back, r0.shape), 1e-6) << c.name;
    }
  }
}

TEST(Adjust, ReportToJson) {
  const AdjustResult r = Adjust(Moved(SoundFace(), {17, 18, 19, 20, 21}, {0, 25}));
  const nlohmann::json j = ToJson(r);
  EXPECT_EQ(j.at("ok"), true);
  ASSERT_FALSE(j.at("before").empty());
  EXPECT_EQ(j.at("before")[0].at("kind"), "brow_into_eye");
  EXPECT_EQ(j.at("before")[0].at("parts")[0], "brow_left");
  EXPECT_TRUE(j.at("after").empty());
  EXPECT_GT(j.at("max_displacement_iod").get<double>(), 0);
}

// The real annotated faces (811 LFPW training shapes): very few break the constraints as
// annotated (each such face was looked at: turned heads whose annotation really crosses, see
// caricature/README.md), and Adjust cures every one with a small move.
TEST(Constraints, RealAnnotatedFaces) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/lfpw_train_68pt");
  int faces = 0, broken = 0;
  double worst_move = 0;
  for (const auto& e :
       std::filesystem::directory_iterator(testing::SharedDataDir() / "shapes/lfpw_train_68pt")) {
    if (e.path().extension() != ".pts") continue;
    const Shape s = landmarks::ReadPts(e.path());
    ++faces;
    const AdjustResult r = Adjust(s);
    if (r.before.empty()) continue;
    ++broken;
    EXPECT_TRUE(r.ok()) << e.path().filename() << ": " << Dump(r.after);
    worst_move = std::max(worst_move, r.max_displacement_iod);
  }
  ASSERT_GT(faces, 100);
  EXPECT_LT(broken, faces / 30) << broken << " of " << faces << " annotated faces flagged";
  EXPECT_LT(worst_move, 0.1);
}

}  // namespace
}  // namespace expcap::caricature
