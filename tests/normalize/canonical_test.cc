// The canonical frame and the normalisation methods: definition, fits, invariance to head
// similarity motion (within 1% of the IOD, on generated people) and sensitivity to tracking noise.
#include "expcap/normalize/canonical.h"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "expcap/normalize/motion.h"
#include "expcap/samples/synthetic.h"

namespace expcap::normalize {
namespace {

using landmarks::Affine2d;
using landmarks::Shape;

Affine2d RandomSimilarity(std::mt19937& rng, double max_translation = 300) {
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
  std::uniform_real_distribution<double> log_scale(std::log(0.25), std::log(4.0));
  std::uniform_real_distribution<double> shift(-max_translation, max_translation);
  const double a = angle(rng), s = std::exp(log_scale(rng));
  Affine2d t;
  t << s * std::cos(a), -s * std::sin(a), shift(rng), s * std::sin(a), s * std::cos(a), shift(rng);
  return t;
}

Shape AddNoise(const Shape& s, double sigma, std::mt19937& rng) {
  // Unit normal scaled by sigma: std::normal_distribution requires a positive deviation (sigma may be 0).
  std::normal_distribution<double> n(0.0, 1.0);
  Shape out = s;
  for (int i = 0; i < landmarks::kNumPoints; ++i) out[i] += sigma * Eigen::Vector2d(n(rng), n(rng));
  return out;
}

// A generated person's expression clip as a track of truth shapes; frame k is mapped by
// image_from_face(k).
landmarks::ShapeSequence Track(const samples::ClipGenerator& clip,
                               const std::vector<Affine2d>& image_from_face) {
  landmarks::ShapeSequence seq;
  seq.meta.fps = clip.options().fps;
  for (int k = 0; k < clip.num_frames(); ++k) {
    landmarks::FrameRecord f;
    f.frame_index = k;
    f.timestamp_s = clip.TimestampOf(k);
    f.success = true;
    f.shape = landmarks::Apply(image_from_face[static_cast<size_t>(k)], clip.TruthInFace(k));
    seq.frames.push_back(f);
  }
  return seq;
}

// Largest point displacement difference between two motions, over all frames and points.
double MaxDifference(const Motion& a, const Motion& b) {
  double worst = 0;
  for (int k = 0; k < a.num_frames(); ++k) {
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      worst = std::max(worst, (a.frames[static_cast<size_t>(k)].displacement[i] -
                               b.frames[static_cast<size_t>(k)].displacement[i])
                                  .norm());
    }
  }
  return worst;
}

constexpr Method kMethods[] = {Method::kTriangle, Method::kSimilarity, Method::kRobustSimilarity,
                               Method::kAffine};

TEST(Canonical, TriangleLandsOnTheDefinedFrame) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const samples::Person person = samples::MakePerson(trial, 1000 + trial);
    const Shape in_image = landmarks::Apply(RandomSimilarity(rng), person.neutral_in_face);
    const Shape c = landmarks::Apply(TriangleCanonicalFromImage(in_image), in_image);
    const Eigen::Vector2d a = c[landmarks::kOuterEyeCornerLeft];
    const Eigen::Vector2d b = c[landmarks::kOuterEyeCornerRight];
    const Eigen::Vector2d n = c[landmarks::kNoseBottom];
    EXPECT_NEAR(((a + b + n) / 3.0).norm(), 0.0, 1e-12);  // origin: centroid
    EXPECT_NEAR(a.y(), b.y(), 1e-12);                     // eyes level
    EXPECT_GT(b.x(), a.x());                              // x from 35 to 44
    EXPECT_GT(n.y(), a.y());                              // y down the face
    EXPECT_NEAR(TriangleArea(c), kCanonicalTriangleArea, 1e-12);
    // The unit is chosen so that a face's IOD is near 1.
    EXPECT_GT(c.InterOcularDistance(), 0.7);
    EXPECT_LT(c.InterOcularDistance(), 1.3);
  }
}

TEST(Canonical, BadTrianglesAreErrors) {
  const Shape good = samples::MakePerson(1, 1).neutral_in_face;
  Shape nan = good;
  nan[landmarks::kNoseBottom].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(TriangleCanonicalFromImage(nan), Error);
  Shape collinear = good;
  collinear[landmarks::kNoseBottom] =
      0.5 * (good[landmarks::kOuterEyeCornerLeft] + good[landmarks::kOuterEyeCornerRight]);
  EXPECT_THROW(TriangleCanonicalFromImage(collinear), Error);
  Shape same = good;
  same[landmarks::kOuterEyeCornerRight] = same[landmarks::kOuterEyeCornerLeft];
  EXPECT_THROW(TriangleCanonicalFromImage(same), Error);
  Affine2d mirror;
  mirror << 1, 0, 0, 0, -1, 0;  // nose above the eyes
  EXPECT_THROW(TriangleCanonicalFromImage(landmarks::Apply(mirror, good)), Error);
  try {
    TriangleCanonicalFromImage(nan);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("point 32"), std::string::npos) << e.what();
  }
}

TEST(Canonical, FitsRecoverKnownTransforms) {
  std::mt19937 rng(11);
  const Shape from = samples::MakePerson(2, 2).neutral_in_face;
  const std::vector<int> all = [] {
    std::vector<int> v;
    for (int i = 0; i < landmarks::kNumPoints; ++i) v.push_back(i);
    return v;
  }();
  for (int trial = 0; trial < 30; ++trial) {
    const Affine2d t = RandomSimilarity(rng);
    const Shape to = landmarks::Apply(t, from);
    EXPECT_LT((FitSimilarity(from, to, all) - t).norm(), 1e-9 * t.norm());
    EXPECT_LT((FitSimilarityRobust(from, to, all, 0.02, 50) - t).norm(), 1e-6 * t.norm());
    Affine2d affine = t;
    affine(0, 1) += 0.2;  // a shear: only the affine fit reproduces it
    const Shape sheared = landmarks::Apply(affine, from);
    const std::array<int, 3> tri = {landmarks::kOuterEyeCornerLeft,
                                    landmarks::kOuterEyeCornerRight, landmarks::kNoseBottom};
    EXPECT_LT((FitAffineExact(from, sheared, tri) - affine).norm(), 1e-9 * affine.norm());
  }
}

TEST(Canonical, RobustFitIgnoresAWrongPoint) {
  const Shape neutral = samples::MakePerson(3, 3).neutral_in_face;
  const Normalizer n(neutral, {});
  const Shape reference = n.neutral_in_canonical();
  Shape wrong = neutral;
  // One stable point off by 40% of the IOD (a tracker jumping to the eyebrow).
  wrong[landmarks::kInnerEyeCornerLeft].y() -= 0.4 * neutral.InterOcularDistance();
  const std::vector<int> stable = DefaultStablePoints();
  const Affine2d exact = n.neutral_canonical_from_image();
  const double ls = (FitSimilarity(wrong, reference, stable) - exact).norm();
  const double robust = (FitSimilarityRobust(wrong, reference, stable, 0.02, 50) - exact).norm();
  EXPECT_LT(robust, 0.25 * ls) << "least squares " << ls << ", robust " << robust;
}

TEST(Canonical, BadOptionsAreErrors) {
  NormalizeOptions o;
  o.stable_points = {1};
  EXPECT_THROW(o.Check(), Error);
  o.stable_points = {1, 1};
  EXPECT_THROW(o.Check(), Error);
  o.stable_points = {1, 59};
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.huber_scale = 0;
  EXPECT_THROW(o.Check(), Error);
  EXPECT_EQ(MethodFromName("similarity"), Method::kSimilarity);
  EXPECT_FALSE(MethodFromName("procrustes").has_value());
}

// The law of 6.2 step 1: the normalised motion of a person does not depend on where the head is,
// how it is turned in the image plane or how large it appears. Per-frame random similarities (a
// head moving arbitrarily between frames) on noise-free truth.
TEST(Invariance, MotionIgnoresHeadSimilarityMotion) {
  std::mt19937 rng(2024);
  const samples::Expression expressions[] = {samples::Expression::kHappiness,
                                             samples::Expression::kSurprise,
                                             samples::Expression::kAnger};
  for (int person_id = 0; person_id < 6; ++person_id) {
    const samples::Person person = samples::MakePerson(person_id, 77 + person_id);
    samples::ClipOptions options;
    options.expression = expressions[person_id % 3];
    options.frames = 40;
    const samples::ClipGenerator clip(person, options);
    std::vector<Affine2d> identity(static_cast<size_t>(clip.num_frames()),
                                   landmarks::IdentityAffine());
    std::vector<Affine2d> moved;
    for (int k = 0; k < clip.num_frames(); ++k) moved.push_back(RandomSimilarity(rng));
    for (Method method : kMethods) {
      MotionOptions mo;
      mo.normalize.method = method;
      const Motion still = ComputeMotion(Track(clip, identity), mo);
      const Motion shaken = ComputeMotion(Track(clip, moved), mo);
      const double iod = still.neutral_in_canonical.InterOcularDistance();
      EXPECT_LT(MaxDifference(still, shaken), 0.01 * iod)
          << MethodName(method) << ", person " << person_id;
      // Far tighter in fact: the maps are exact up to rounding.
      EXPECT_LT(MaxDifference(still, shaken), 1e-6 * iod) << MethodName(method);
    }
  }
}

// With tracking-like noise the methods differ: the error of the normalised motion against the
// noise-free motion, as a fraction of the IOD. Numbers reported in normalize/README.md.
TEST(Invariance, NoiseSensitivityOfTheMethods) {
  std::mt19937 rng(99);
  const double sigma_px = 1.0;  // per-point tracking noise, pixels, on a 100 px IOD
  double rms[4] = {0, 0, 0, 0}, rms_outlier[4] = {0, 0, 0, 0};
  int count = 0;
  for (int person_id = 0; person_id < 5; ++person_id) {
    const samples::Person person = samples::MakePerson(person_id, 500 + person_id);
    samples::ClipOptions options;
    options.expression = samples::Expression::kHappiness;
    options.frames = 40;
    options.head = {20.0, 10.0, 0.1, 2.0};
    const samples::ClipGenerator clip(person, options);
    std::vector<Affine2d> head;
    for (int k = 0; k < clip.num_frames(); ++k) head.push_back(clip.ImageFromFace(k));
    const landmarks::ShapeSequence clean = Track(clip, head);
    landmarks::ShapeSequence noisy = clean, outlier = clean;
    std::uniform_int_distribution<size_t> pick(0, DefaultStablePoints().size() - 1);
    for (size_t k = 0; k < clean.frames.size(); ++k) {
      // The neutral frame stays clean so that every method shares the reference.
      if (k == 0) continue;
      noisy.frames[k].shape = AddNoise(clean.frames[k].shape, sigma_px, rng);
      outlier.frames[k].shape = noisy.frames[k].shape;
      // One stable point per frame off by 15% of the IOD (a tracker glitch).
      const int bad = DefaultStablePoints()[pick(rng)];
      outlier.frames[k].shape[bad] += Eigen::Vector2d(0, -15.0);
    }
    for (int m = 0; m < 4; ++m) {
      MotionOptions mo;
      mo.normalize.method = kMethods[m];
      const Motion truth = ComputeMotion(clean, mo);
      const Motion with_noise = ComputeMotion(noisy, mo);
      const Motion with_outlier = ComputeMotion(outlier, mo);
      const double iod = truth.neutral_in_canonical.InterOcularDistance();
      for (int k = 1; k < truth.num_frames(); ++k) {
        for (int i = 0; i < landmarks::kNumPoints; ++i) {
          const auto& t = truth.frames[static_cast<size_t>(k)].displacement[i];
          rms[m] += (with_noise.frames[static_cast<size_t>(k)].displacement[i] - t).squaredNorm() /
                    (iod * iod);
          rms_outlier[m] +=
              (with_outlier.frames[static_cast<size_t>(k)].displacement[i] - t).squaredNorm() /
              (iod * iod);
        }
      }
    }
    count += (clip.num_frames() - 1) * landmarks::kNumPoints;
  }
  for (int m = 0; m < 4; ++m) {
    rms[m] = std::sqrt(rms[m] / count);
    rms_outlier[m] = std::sqrt(rms_outlier[m] / count);
    std::printf("[noise] %-18s RMS error %.3f%% IOD (noise 1%% IOD); with a 15%% outlier %.3f%%\n",
                std::string(MethodName(kMethods[m])).c_str(), 100 * rms[m], 100 * rms_outlier[m]);
    ::testing::Test::RecordProperty(std::string(MethodName(kMethods[m])) + "_rms_pct",
                                    std::to_string(100 * rms[m]));
  }
  // The error of any method stays of the order of the noise itself (1% of the IOD per axis,
  // 1.41% as a 2D vector): normalisation must not blow noise up.
  for (int m = 0; m < 4; ++m) EXPECT_LT(rms[m], 0.03) << MethodName(kMethods[m]);
  // Fitting many stable points averages their noise; three points do not.
  EXPECT_LT(rms[1], rms[0]);
  EXPECT_LT(rms[1], rms[3]);
  // The affine map has two more degrees of freedom fitted to the same three points.
  EXPECT_GT(rms[3], rms[0]);
  // Against a gross error on a stable point the Huber loss beats least squares.
  EXPECT_LT(rms_outlier[2], rms_outlier[1]);
}

}  // namespace
}  // namespace expcap::normalize
