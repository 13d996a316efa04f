// Recovery (paper 6.2 steps 2-3): averaging generated people whose expressions are known gives
// back the generator's population-mean expression, mapped into the canonical frame, within 2% of
// the IOD at every frame, also when each person's timing differs; without time alignment the
// error is larger.
#include "expcap/averaging/average.h"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "expcap/normalize/canonical.h"
#include "expcap/samples/synthetic.h"

namespace expcap::averaging {
namespace {

using landmarks::Shape;

constexpr double kFps = 25;
constexpr int kClipFrames = 100;        // 4 s
constexpr int kReferenceFrames = 80;    // the expression lasts 0.8 * 4 s / speed: 80 frames at 1
constexpr int kPeople = 24;

samples::ClipOptions Options(samples::Expression e) {
  samples::ClipOptions o;
  o.expression = e;
  o.frames = kClipFrames;
  o.fps = kFps;
  o.head = {15.0, 8.0, 0.08, 2.5};  // the head moves, turns and scales meanwhile
  return o;
}

// Person p of a population whose timing differs: onset delays of 3..10 frames and expression
// lengths of 64..86 frames (speeds 1.25..0.93), chosen so the true segment is a whole number of
// frames and ends inside the clip. Their expression gains are spread evenly over the generator's
// range 0.8..1.2 so that their mean is exactly the population's 1 (with random gains, 24 people
// leave a sampling error of the mean of about 2.4%, which on the 0.28 IOD jaw drop of surprise is
// 0.7% of the IOD by itself); the personal styles stay random.
struct Sample {
  samples::Person person;
  int onset = 0, length = 0;
};
std::vector<Sample> Population(int count) {
  std::vector<Sample> out;
  for (int p = 0; p < count; ++p) {
    Sample s;
    s.person = samples::MakePerson(p, 4000 + static_cast<uint64_t>(p));
    s.onset = 3 + (p * 5) % 8;
    s.length = 64 + (p * 7) % 23;
    s.person.onset_delay_s = s.onset / kFps;
    s.person.speed = static_cast<double>(kReferenceFrames) / s.length;
    s.person.expression_gain = count > 1 ? 0.8 + 0.4 * ((p * 7) % count) / (count - 1.0) : 1.0;
    out.push_back(s);
  }
  return out;
}

// The truth: the population-mean displacement at the reference person's intensity of frame k,
// mapped from the face frame (IOD units) into the canonical frame of the mean face. The face
// frame and the canonical frame share their x axis (35 -> 44) and y down, so the map is the
// uniform scale of the mean face's triangle normalisation (its rotation part is the identity).
std::vector<Shape> Truth(samples::Expression e, int frames, const std::vector<double>& intensity) {
  const landmarks::Affine2d canonical_from_face =
      normalize::TriangleCanonicalFromImage(samples::MeanNeutralShape());
  const Eigen::Matrix2d linear = canonical_from_face.leftCols<2>();
  EXPECT_NEAR(linear(0, 1), 0.0, 1e-12);
  const Shape mean = samples::MeanExpressionDisplacement(e);
  std::vector<Shape> out;
  for (int k = 0; k < frames; ++k) {
    Shape s;
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      s[i] = linear * mean[i] * intensity[static_cast<size_t>(k)];
    }
    out.push_back(s);
  }
  return out;
}

// Intensity of the reference person (speed 1, no delay) over its 81 segment frames.
std::vector<double> ReferenceIntensity(samples::Expression e) {
  samples::Person ref = samples::MakePerson(0, 1);
  ref.speed = 1.0;
  ref.onset_delay_s = 0.0;
  std::vector<double> a;
  for (int k = 0; k <= kReferenceFrames; ++k) {
    a.push_back(samples::IntensityAt(ref, Options(e), k / kFps));
  }
  return a;
}

double CanonicalIodOfMeanFace() {
  const Shape m = samples::MeanNeutralShape();
  return landmarks::Apply(normalize::TriangleCanonicalFromImage(m), m).InterOcularDistance();
}

// Worst point error over all frames, as a fraction of the canonical IOD.
double WorstError(const Expression& e, const std::vector<Shape>& truth) {
  EXPECT_EQ(e.num_frames(), static_cast<int>(truth.size()));
  double worst = 0;
  for (int k = 0; k < e.num_frames(); ++k) {
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      worst = std::max(worst, (e.mean_displacement[static_cast<size_t>(k)][i] -
                               truth[static_cast<size_t>(k)][i]).norm());
    }
  }
  return worst / CanonicalIodOfMeanFace();
}

std::vector<ExpressionSample> MakeSamples(samples::Expression e, const std::vector<Sample>& pop,
                                          normalize::Method method, bool whole_clip) {
  std::vector<ExpressionSample> out;
  for (const Sample& s : pop) {
    const samples::ClipGenerator clip(s.person, Options(e));
    normalize::MotionOptions mo;
    mo.normalize.method = method;
    ExpressionSample sample;
    sample.motion = normalize::ComputeMotion(clip.TruthSequence("person.mp4"), mo);
    sample.person = "person " + std::to_string(s.person.id);
    sample.segment = whole_clip ? normalize::SegmentFromRange(sample.motion, 0, kClipFrames - 1)
                                : normalize::SegmentFromRange(sample.motion, s.onset,
                                                              s.onset + s.length);
    out.push_back(std::move(sample));
  }
  return out;
}

TEST(Average, RecoversTheMeanExpressionDespiteDifferentTimings) {
  const std::vector<Sample> pop = Population(kPeople);
  for (samples::Expression e : {samples::Expression::kHappiness, samples::Expression::kSurprise}) {
    const std::vector<Shape> truth = Truth(e, kReferenceFrames + 1, ReferenceIntensity(e));
    const auto data = MakeSamples(e, pop, normalize::Method::kTriangle, false);
    AverageOptions o;
    o.num_frames = kReferenceFrames + 1;
    o.alignment = TimeAlignment::kLinear;
    const Expression linear = AverageExpression(data, samples::ExpressionName(e), o);
    o.alignment = TimeAlignment::kDtw;
    const Expression dtw = AverageExpression(data, samples::ExpressionName(e), o);
    o.alignment = TimeAlignment::kNone;
    const Expression none = AverageExpression(data, samples::ExpressionName(e), o);
    const double err_linear = WorstError(linear, truth), err_dtw = WorstError(dtw, truth);
    const double err_none = WorstError(none, truth);
    std::printf("[recovery] %s, %d people: worst error linear %.2f%%, dtw %.2f%%, none %.2f%% IOD\n",
                std::string(samples::ExpressionName(e)).c_str(), kPeople, 100 * err_linear, 100 * err_dtw,
                100 * err_none);
    EXPECT_LT(err_linear, 0.02) << samples::ExpressionName(e);
    EXPECT_LT(err_dtw, 0.02) << samples::ExpressionName(e);
    // Without alignment, frames "at the same timing" are not the same phase of the expression.
    EXPECT_GT(err_none, 2 * err_linear) << samples::ExpressionName(e);
    EXPECT_GT(err_none, 0.02) << samples::ExpressionName(e);
    EXPECT_EQ(linear.kind, ExpressionKind::kAverage);
    EXPECT_EQ(linear.contributors.size(), static_cast<size_t>(kPeople));
    const int apex = linear.apex_index;
    EXPECT_GT(apex, 20);
    EXPECT_LT(apex, 60);
  }
}

// The whole chain without any hand-given range: segments found automatically in every
// person's motion (cut at 5% of each one's own rise, so at the same phase whatever the gain),
// aligned linearly, averaged. The truth is the reference person's intensity over its own
// automatically found segment.
TEST(Average, RecoversTheMeanFromAutomaticSegments) {
  const samples::Expression e = samples::Expression::kHappiness;
  const std::vector<Sample> pop = Population(kPeople);
  std::vector<ExpressionSample> data = MakeSamples(e, pop, normalize::Method::kTriangle, false);
  for (ExpressionSample& s : data) {
    const auto found = normalize::FindSegments(s.motion, {});
    ASSERT_EQ(found.size(), 1u) << s.person;
    s.segment = found[0];
  }
  samples::Person ref = pop[0].person;
  ref.speed = 1.0;
  ref.onset_delay_s = 5 / kFps;
  const samples::ClipGenerator ref_clip(ref, Options(e));
  const auto ref_segments =
      normalize::FindSegments(normalize::ComputeMotion(ref_clip.TruthSequence(), {}), {});
  ASSERT_EQ(ref_segments.size(), 1u);
  const int frames = 41;
  std::vector<double> intensity;
  for (int k = 0; k < frames; ++k) {
    const double f = ref_segments[0].onset +
                     k * static_cast<double>(ref_segments[0].offset - ref_segments[0].onset) /
                         (frames - 1);
    intensity.push_back(samples::IntensityAt(ref, Options(e), f / kFps));
  }
  AverageOptions o;
  o.num_frames = frames;
  const double err = WorstError(AverageExpression(data, "happiness", o), Truth(e, frames, intensity));
  std::printf("[recovery] happiness, automatic segments: worst error %.2f%% IOD\n", 100 * err);
  EXPECT_LT(err, 0.02);
}

// Every normalisation method recovers the mean; they differ in how much expression motion of
// the points they hold fixed leaks into the others (numbers in normalize/README.md).
TEST(Average, RecoveryByNormalisationMethod) {
  const std::vector<Sample> pop = Population(kPeople);
  for (samples::Expression e : {samples::Expression::kHappiness, samples::Expression::kAnger}) {
    const std::vector<Shape> truth = Truth(e, kReferenceFrames + 1, ReferenceIntensity(e));
    for (normalize::Method m : {normalize::Method::kTriangle, normalize::Method::kSimilarity,
                                normalize::Method::kRobustSimilarity, normalize::Method::kAffine}) {
      AverageOptions o;
      o.num_frames = kReferenceFrames + 1;
      const double err =
          WorstError(AverageExpression(MakeSamples(e, pop, m, false), "x", o), truth);
      std::printf("[method] %s, %s: worst error %.2f%% IOD\n",
                  std::string(samples::ExpressionName(e)).c_str(),
                  std::string(normalize::MethodName(m)).c_str(), 100 * err);
      EXPECT_LT(err, 0.02) << normalize::MethodName(m);
    }
  }
}

TEST(Average, DtwAlignsWhatLinearResamplingCannot) {
  // Whole clips as segments: the onsets differ by up to 7 frames and the speeds by 35%, so
  // resampling the clips linearly does not line the expressions up; DTW does. Measured by the
  // spread of the people's aligned displacements (what misalignment inflates) and at the apex.
  const std::vector<Sample> pop = Population(kPeople);
  const samples::Expression e = samples::Expression::kSurprise;
  const auto data = MakeSamples(e, pop, normalize::Method::kTriangle, true);
  AverageOptions o;
  o.num_frames = kClipFrames;
  o.alignment = TimeAlignment::kLinear;
  const Expression linear = AverageExpression(data, "surprise", o);
  o.alignment = TimeAlignment::kDtw;
  const Expression dtw = AverageExpression(data, "surprise", o);
  const std::vector<Shape> apex_truth = Truth(e, 1, {1.0});
  auto apex_error = [&](const Expression& x) {
    double worst = 0;
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      worst = std::max(worst, (x.mean_displacement[static_cast<size_t>(x.apex_index)][i] -
                               apex_truth[0][i]).norm());
    }
    return worst / CanonicalIodOfMeanFace();
  };
  auto mean_spread = [](const Expression& x) {
    double sum = 0;
    for (const Shape& sd : x.stddev_displacement) {
      for (int i = 0; i < landmarks::kNumPoints; ++i) sum += sd[i].norm();
    }
    return sum / (x.num_frames() * landmarks::kNumPoints);
  };
  std::printf("[dtw] whole clips: apex error linear %.2f%%, dtw %.2f%% IOD; mean spread linear "
              "%.4f, dtw %.4f canonical units\n",
              100 * apex_error(linear), 100 * apex_error(dtw), mean_spread(linear),
              mean_spread(dtw));
  EXPECT_LT(apex_error(dtw), 0.02);
  EXPECT_LT(mean_spread(dtw), 0.7 * mean_spread(linear));
}

TEST(Average, PersonalExpressionIsThatPersonsOwnMotion) {
  const std::vector<Sample> pop = Population(1);
  const auto data = MakeSamples(samples::Expression::kHappiness, pop,
                                normalize::Method::kTriangle, false);
  AverageOptions o;
  o.alignment = TimeAlignment::kNone;
  const Expression own = PersonalExpression(data[0], "happiness", o);
  EXPECT_EQ(own.kind, ExpressionKind::kPersonal);
  ASSERT_EQ(own.num_frames(), data[0].segment.num_frames());
  for (int k = 0; k < own.num_frames(); ++k) {
    const auto& d = data[0].motion.frames[static_cast<size_t>(data[0].segment.onset + k)].displacement;
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      EXPECT_EQ(own.mean_displacement[static_cast<size_t>(k)][i], d[i]);
      EXPECT_EQ(own.stddev_displacement[static_cast<size_t>(k)][i].norm(), 0.0);
    }
  }
  const Contributor& c = own.contributors.at(0);
  EXPECT_EQ(c.video, "person.mp4");
  EXPECT_EQ(c.first_frame, pop[0].onset);
  EXPECT_EQ(c.last_frame, pop[0].onset + pop[0].length);
  EXPECT_EQ(c.normalization, "triangle");
  o.alignment = TimeAlignment::kLinear;
  o.num_frames = 21;
  EXPECT_EQ(PersonalExpression(data[0], "happiness", o).num_frames(), 21);
}

TEST(Average, BadInputIsAnError) {
  AverageOptions o;
  EXPECT_THROW(AverageExpression({}, "x", o), Error);
  o.num_frames = 1;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.dtw_band = 0;
  EXPECT_THROW(o.Check(), Error);
  const std::vector<Sample> pop = Population(1);
  auto data = MakeSamples(samples::Expression::kAnger, pop, normalize::Method::kTriangle, false);
  data[0].segment.offset = 1000;
  EXPECT_THROW(AverageExpression(data, "anger", {}), Error);
}

}  // namespace
}  // namespace expcap::averaging
