// Expression segments found from the motion magnitude: a long recording with several expressions
// splits into one segment each, at the true onset, apex and offset; a neutral one has none.
#include "expcap/normalize/segments.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "expcap/samples/synthetic.h"

namespace expcap::normalize {
namespace {

struct Episode {
  samples::Expression expression;
  int onset, apex_start, apex_end, offset;  // frames: rise onset..apex_start, fall apex_end..offset
};

double Smooth(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

// A generated person making each episode's expression in turn, with tracking-like noise.
landmarks::ShapeSequence LongRecording(const samples::Person& person,
                                       const std::vector<Episode>& episodes, int frames,
                                       double sigma_px) {
  std::mt19937 rng(3);
  // Unit normal scaled by sigma_px: std::normal_distribution requires a positive deviation.
  std::normal_distribution<double> noise(0.0, 1.0);
  landmarks::ShapeSequence seq;
  seq.meta.fps = 25;
  for (int k = 0; k < frames; ++k) {
    landmarks::Shape face = person.neutral_in_face;
    for (const Episode& e : episodes) {
      double a = 0;
      if (k > e.onset && k < e.apex_start) a = Smooth((k - e.onset) / double(e.apex_start - e.onset));
      if (k >= e.apex_start && k <= e.apex_end) a = 1;
      if (k > e.apex_end && k < e.offset) a = 1 - Smooth((k - e.apex_end) / double(e.offset - e.apex_end));
      if (a > 0) face = face + samples::PersonExpressionDisplacement(person, e.expression, a);
    }
    landmarks::FrameRecord f;
    f.frame_index = k;
    f.timestamp_s = k / 25.0;
    f.success = true;
    landmarks::Affine2d head;
    const double angle = 0.15 * std::sin(0.05 * k);
    head << 1.2 * std::cos(angle), -1.2 * std::sin(angle), 320 + 10 * std::sin(0.03 * k),
        1.2 * std::sin(angle), 1.2 * std::cos(angle), 240;
    f.shape = landmarks::Apply(head, face);
    for (int i = 0; i < landmarks::kNumPoints; ++i) f.shape[i] += sigma_px * Eigen::Vector2d(noise(rng), noise(rng));
    seq.frames.push_back(f);
  }
  return seq;
}

TEST(Segments, SeveralExpressionsSplitIntoSegments) {
  const samples::Person person = samples::MakePerson(1, 21);
  const std::vector<Episode> episodes = {
      {samples::Expression::kHappiness, 20, 40, 55, 75},
      {samples::Expression::kSurprise, 110, 122, 135, 150},
      {samples::Expression::kAnger, 190, 215, 230, 260}};
  // 1.2 px noise on a 120 px IOD: about a dlib-like 1% of the IOD.
  const Motion motion = ComputeMotion(LongRecording(person, episodes, 300, 1.2), {});
  const std::vector<Segment> segments = FindSegments(motion, {});
  ASSERT_EQ(segments.size(), episodes.size());
  for (size_t s = 0; s < segments.size(); ++s) {
    const Episode& e = episodes[s];
    // Onset inside the rise and offset inside the fall: with noise of this size the start of a
    // smooth rise of a weak expression (a smile moves 12 of 59 points) is buried in the noise,
    // so the cut comes later the weaker the expression (see the noise-free test for exactness).
    EXPECT_GE(segments[s].onset, e.onset - 3) << "segment " << s;
    EXPECT_LT(segments[s].onset, e.apex_start) << "segment " << s;
    EXPECT_GT(segments[s].offset, e.apex_end) << "segment " << s;
    EXPECT_LE(segments[s].offset, e.offset + 3) << "segment " << s;
    EXPECT_GE(segments[s].apex, e.apex_start - 3) << "segment " << s;
    EXPECT_LE(segments[s].apex, e.apex_end + 3) << "segment " << s;
    EXPECT_GT(segments[s].peak_magnitude, 0.02);
  }
}

TEST(Segments, NeutralRecordingHasNone) {
  const samples::Person person = samples::MakePerson(2, 22);
  const Motion motion = ComputeMotion(LongRecording(person, {}, 200, 1.2), {});
  EXPECT_TRUE(FindSegments(motion, {}).empty());
}

TEST(Segments, NoiseFreeSegmentStartsAndEndsAtRest) {
  const samples::Person person = samples::MakePerson(3, 23);
  const Motion motion = ComputeMotion(
      LongRecording(person, {{samples::Expression::kHappiness, 10, 30, 40, 60}}, 80, 0.0), {});
  SegmentOptions o;
  o.smoothing_s = 0;
  const std::vector<Segment> segments = FindSegments(motion, o);
  ASSERT_EQ(segments.size(), 1u);
  // The 5%-of-peak cut falls on the second or third frame of the rise; the onset frame before.
  EXPECT_NEAR(segments[0].onset, 11, 2);
  EXPECT_NEAR(segments[0].offset, 59, 2);
  EXPECT_GE(segments[0].apex, 30);
  EXPECT_LE(segments[0].apex, 40);
}

TEST(Segments, UserRangeFindsItsApex) {
  const samples::Person person = samples::MakePerson(4, 24);
  const Motion motion = ComputeMotion(
      LongRecording(person, {{samples::Expression::kSurprise, 10, 20, 22, 40}}, 50, 0.0), {});
  const Segment s = SegmentFromRange(motion, 5, 45);
  EXPECT_EQ(s.onset, 5);
  EXPECT_EQ(s.offset, 45);
  EXPECT_GE(s.apex, 19);
  EXPECT_LE(s.apex, 23);
  EXPECT_THROW(SegmentFromRange(motion, 30, 20), Error);
  EXPECT_THROW(SegmentFromRange(motion, -1, 20), Error);
  EXPECT_THROW(SegmentFromRange(motion, 10, 50), Error);
  SegmentOptions bad;
  bad.low_factor = 10;
  bad.high_factor = 5;
  EXPECT_THROW(FindSegments(motion, bad), Error);
}

}  // namespace
}  // namespace expcap::normalize
