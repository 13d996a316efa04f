// The comparison metric against errors known by construction.
#include "expcap/landmarks/compare.h"

#include <cmath>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "expcap/base/error.h"

namespace expcap::landmarks {
namespace {

using ::testing::HasSubstr;

// A face-like shape with IOD exactly 100 (outer eye corners at x = 100 and 200).
Shape ReferenceShape() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(50, 250);
  Shape s;
  for (int i = 0; i < kNumPoints; ++i) s[i] = {u(rng), u(rng)};
  s[kOuterEyeCornerLeft] = {100, 120};
  s[kOuterEyeCornerRight] = {200, 120};
  return s;
}

FrameRecord Frame(int64_t index, const Shape& shape, bool success = true) {
  FrameRecord f;
  f.frame_index = index;
  f.timestamp_s = static_cast<double>(index) / 25.0;
  f.success = success;
  f.confidence = success ? 1.0 : 0.0;
  f.shape = shape;
  return f;
}

Shape Shifted(const Shape& s, const Eigen::Vector2d& d, std::optional<Part> only = std::nullopt) {
  Shape out = s;
  for (int i = 0; i < kNumPoints; ++i) {
    if (!only || Point(i).part == *only) out[i] += d;
  }
  return out;
}

TEST(Compare, UniformShiftGivesShiftOverIod) {
  const Shape ref = ReferenceShape();
  ShapeSequence track, reference;
  // Frame k is shifted by k pixels (3-4-5 triangle scaled): NME = k / 100.
  for (int k = 0; k < 20; ++k) {
    reference.frames.push_back(Frame(k, ref));
    track.frames.push_back(Frame(k, Shifted(ref, Eigen::Vector2d(0.6 * k, 0.8 * k))));
  }
  const CompareResult r = CompareSequences(track, reference);
  EXPECT_EQ(r.frames_compared, 20);
  EXPECT_EQ(r.frames_evaluated, 20);
  EXPECT_EQ(r.track_failures, 0);
  ASSERT_EQ(r.frames.size(), 20u);
  for (int k = 0; k < 20; ++k) {
    EXPECT_NEAR(r.frames[static_cast<size_t>(k)].nme, k / 100.0, 1e-12);
    for (double p : r.frames[static_cast<size_t>(k)].part_nme) EXPECT_NEAR(p, k / 100.0, 1e-12);
  }
  EXPECT_NEAR(r.mean_nme, 9.5 / 100.0, 1e-12);
  EXPECT_NEAR(r.median_nme, 9.5 / 100.0, 1e-12);
  EXPECT_NEAR(r.p95_nme, 18.05 / 100.0, 1e-12);  // numpy.percentile(range(20), 95) = 18.05
  EXPECT_EQ(r.worst_frame_index, 19);
  EXPECT_NEAR(r.worst_nme, 0.19, 1e-12);
  // Frames 11..19 are over 10 %.
  EXPECT_NEAR(r.fraction_over_threshold, 9.0 / 20.0, 1e-12);
}

TEST(Compare, PartErrorIsolatesTheMovedPart) {
  const Shape ref = ReferenceShape();
  ShapeSequence track, reference;
  reference.frames.push_back(Frame(0, ref));
  reference.frames.push_back(Frame(1, ref));
  track.frames.push_back(Frame(0, Shifted(ref, {0, 10}, Part::kMouth)));
  track.frames.push_back(Frame(1, Shifted(ref, {0, 10}, Part::kMouth)));
  const CompareResult r = CompareSequences(track, reference);
  EXPECT_NEAR(r.part_mean_nme[static_cast<size_t>(Part::kMouth)], 0.10, 1e-12);
  for (Part p : kAllParts) {
    if (p != Part::kMouth) {
      EXPECT_EQ(r.part_mean_nme[static_cast<size_t>(p)], 0.0) << PartName(p);
    }
  }
  EXPECT_NEAR(r.mean_nme, 0.10 * 12.0 / 59.0, 1e-12);
}

TEST(Compare, TrackFailuresAndMissingFramesAreCountedNotDropped) {
  const Shape ref = ReferenceShape();
  ShapeSequence track, reference;
  for (int k = 0; k < 10; ++k) reference.frames.push_back(Frame(k, ref, k != 9));
  for (int k = 0; k < 8; ++k) {
    // Frames 2 and 3 lost; 8 and 9 missing altogether; 20 has no reference.
    track.frames.push_back(Frame(k, Shifted(ref, {1, 0}), k != 2 && k != 3));
  }
  track.frames.push_back(Frame(20, ref));
  const CompareResult r = CompareSequences(track, reference);
  EXPECT_EQ(r.reference_failures, 1);  // frame 9
  EXPECT_EQ(r.frames_evaluated, 9);
  EXPECT_EQ(r.frames_compared, 6);
  EXPECT_EQ(r.track_failures, 3);  // 2, 3 (success=0) and 8 (missing)
  EXPECT_EQ(r.track_missing, 1);
  EXPECT_EQ(r.track_unmatched, 1);
  EXPECT_NEAR(r.mean_nme, 0.01, 1e-12);
  EXPECT_NEAR(r.fraction_over_threshold, 3.0 / 9.0, 1e-12);
  int failed = 0;
  for (const auto& f : r.frames) {
    if (f.track_failed) {
      ++failed;
      EXPECT_TRUE(std::isnan(f.nme));
      EXPECT_TRUE(f.frame_index == 2 || f.frame_index == 3 || f.frame_index == 8);
    }
  }
  EXPECT_EQ(failed, 3);
}

TEST(Compare, OneFrameFileStandsForFrameZero) {
  const Shape ref = ReferenceShape();
  ShapeSequence single, track;
  single.frames.push_back(Frame(0, ref));
  single.frames[0].frame_index = 42;  // e.g. a .pts of some frame: still compared with frame 0
  for (int k = 0; k < 5; ++k) track.frames.push_back(Frame(k, Shifted(ref, {k + 2.0, 0})));
  const CompareResult r = CompareSequences(track, single);
  EXPECT_EQ(r.frames_compared, 1);
  EXPECT_NEAR(r.mean_nme, 0.02, 1e-12);
  const CompareResult back = CompareSequences(single, track);
  EXPECT_EQ(back.frames_compared, 1);
  EXPECT_EQ(back.track_missing, 4);
  // Normalised by the reference's IOD: the track shape is the same as the reference here.
  EXPECT_NEAR(back.mean_nme, 0.02, 1e-12);
}

TEST(Compare, PercentileMatchesNumpyDefault) {
  EXPECT_DOUBLE_EQ(Percentile({3, 1, 2}, 50), 2.0);
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4}, 50), 2.5);
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4}, 95), 3.85);
  EXPECT_DOUBLE_EQ(Percentile({5}, 95), 5.0);
  EXPECT_TRUE(std::isnan(Percentile({}, 50)));
}

TEST(Compare, UnusableInputIsRefused) {
  const Shape ref = ReferenceShape();
  ShapeSequence a, b;
  a.frames.push_back(Frame(0, ref));
  a.frames.push_back(Frame(1, ref));
  b.frames.push_back(Frame(5, ref));
  b.frames.push_back(Frame(6, ref));
  auto message = [](auto fn) {
    try {
      fn();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(message([&] { CompareSequences(a, b); }), HasSubstr("no frame index is in both files"));
  EXPECT_THAT(message([&] { CompareSequences(a, ShapeSequence{}); }), HasSubstr("reference has no frames"));
  ShapeSequence lost = a;
  for (auto& f : lost.frames) f.success = false;
  EXPECT_THAT(message([&] { CompareSequences(a, lost); }), HasSubstr("no successful frame"));
  ShapeSequence degenerate = a;
  degenerate.frames[1].shape[kOuterEyeCornerRight] = degenerate.frames[1].shape[kOuterEyeCornerLeft];
  EXPECT_THAT(message([&] { CompareSequences(a, degenerate); }), HasSubstr("reference frame 1: outer eye corners"));
  CompareOptions bad;
  bad.threshold = -1;
  EXPECT_THAT(message([&] { CompareSequences(a, a, bad); }), HasSubstr("threshold"));
}

}  // namespace
}  // namespace expcap::landmarks
