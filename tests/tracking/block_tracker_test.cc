// Block tracker core (paper 6.1 steps 2-3) on a textured image moved by known similarities:
// accuracy against exact ground truth, stabilisation, loss and re-acquisition, input checks.
#include "expcap/tracking/block_tracker.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <thread>

#include <Eigen/LU>

#include "expcap/base/error.h"
#include "expcap/base/two_lanes.h"
#include "texture_helpers.h"

namespace expcap::tracking {
namespace {

using landmarks::Affine2d;
using landmarks::Shape;
using landmarks::Apply;

// The points here are a grid on a random texture, not a face: the face shape model
// (BlockTrackerOptions::shape_tolerance_iod, tests/tracking/shape_constraint_test.cc) is off.
BlockTrackerOptions GridOptions() {
  BlockTrackerOptions o;
  o.shape_tolerance_iod = 0;
  return o;
}

// Head motion of frame k: rotation up to 8 deg, scale +-5 %, translation up to 25 px.
Affine2d MotionAt(int k, const Eigen::Vector2d& centre) {
  const double t = k / 25.0;
  return testing::Similarity(centre, 8.0 * std::sin(2 * M_PI * t / 3.0),
                             1.0 + 0.05 * std::sin(2 * M_PI * t / 2.3),
                             {25.0 * std::sin(2 * M_PI * t / 3.1), 15.0 * std::cos(2 * M_PI * t / 2.7) - 15.0});
}

TEST(BlockTracker, FollowsSimilarityMotionWithinOnePercentIod) {
  const cv::Mat texture = testing::Texture(480, 360, 21, 2.0, /*bgr=*/true);
  const Eigen::Vector2d centre(240, 180);
  const Shape first = testing::GridShape(centre, 18.0);
  for (auto strategy : {SearchStrategy::kDiamond, SearchStrategy::kPyramid, SearchStrategy::kFull}) {
    BlockTrackerOptions o = GridOptions();
    o.match.strategy = strategy;
    BlockTracker tracker(o);
    tracker.Start(testing::Warp(texture, MotionAt(0, centre)), Apply(MotionAt(0, centre), first));
    double sum = 0.0, worst = 0.0;
    const int frames = 80;
    for (int k = 1; k < frames; ++k) {
      const Affine2d motion = MotionAt(k, centre);
      const TrackStep step = tracker.Track(testing::Warp(texture, motion));
      ASSERT_TRUE(step.success) << "frame " << k;
      const Shape truth = Apply(motion, first);
      const double nme = landmarks::NormalizedMeanError(step.shape_in_image, truth);
      sum += nme;
      worst = std::max(worst, nme);
      EXPECT_GT(step.confidence, 0.8);
      // Stabilisation maps this frame's points back onto the first frame's.
      const Shape back = Apply(step.stabilized_from_image, truth);
      EXPECT_LT((back[landmarks::kInnerEyeCornerLeft] - first[landmarks::kInnerEyeCornerLeft]).norm(), 0.5);
      EXPECT_LT(landmarks::NormalizedMeanError(back, first), 0.01);
    }
    const double mean = sum / (frames - 1);
    std::printf("%s: mean NME %.4f%%, max %.4f%%\n",
                std::string(SearchStrategyName(strategy)).c_str(), 100 * mean, 100 * worst);
    EXPECT_LT(mean, 0.005) << SearchStrategyName(strategy);
    EXPECT_LT(worst, 0.02) << SearchStrategyName(strategy);
  }
}

// A second thread that joins in the matching of a frame's points (HelpMatch, as the fit's lane
// does in track_video.cc once its fit is done) changes nothing: the same points, bit for bit,
// as one thread alone, and it did match some of them.
TEST(BlockTracker, HelpFromAnotherThreadGivesTheSameTrack) {
  const cv::Mat texture = testing::Texture(480, 360, 21, 2.0, /*bgr=*/true);
  const Eigen::Vector2d centre(240, 180);
  const Shape first = testing::GridShape(centre, 18.0);
  BlockTracker alone(GridOptions()), helped(GridOptions());
  alone.Start(testing::Warp(texture, MotionAt(0, centre)), Apply(MotionAt(0, centre), first));
  helped.Start(testing::Warp(texture, MotionAt(0, centre)), Apply(MotionAt(0, centre), first));
  TwoLanes lanes;
  int helped_points = 0;
  for (int k = 1; k < 40; ++k) {
    const cv::Mat frame = testing::Warp(texture, MotionAt(k, centre));
    const TrackStep a = alone.Track(frame);
    TrackStep b;
    std::atomic<bool> stabilised{false}, helper_done{false};
    // On odd frames the blocks' lane waits in on_stabilised until the helper is done, so the
    // helper matches every point whatever the scheduler does; on even frames the two race.
    const bool helper_first = k % 2 == 1;
    lanes.Run([&](int lane) {
      if (lane == 0) {
        b = helped.Track(frame, [&](const Shape&) {
          stabilised.store(true);
          while (helper_first && !helper_done.load()) std::this_thread::yield();
        });
      } else {
        while (!stabilised.load()) std::this_thread::yield();
        helped_points += helped.HelpMatch();
        helper_done.store(true);
      }
    });
    ASSERT_TRUE(a.success && b.success) << "frame " << k;
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      ASSERT_EQ(a.shape_in_image[i], b.shape_in_image[i]) << "frame " << k << " point " << i;
      ASSERT_EQ(a.point_confidence[static_cast<size_t>(i)], b.point_confidence[static_cast<size_t>(i)]);
    }
    EXPECT_EQ(a.confidence, b.confidence);
  }
  EXPECT_GE(helped_points, 20 * (landmarks::kNumPoints - 2));  // the odd frames' points at least
  // Outside a Track there is nothing to help with.
  EXPECT_EQ(helped.HelpMatch(), 0);
}

TEST(BlockTracker, MarksLostFrameAndReacquires) {
  const cv::Mat texture = testing::Texture(400, 300, 22, 2.0);
  const Eigen::Vector2d centre(200, 150);
  const Shape first = testing::GridShape(centre, 16.0);
  BlockTracker tracker(GridOptions());
  tracker.Start(texture, first);
  // The face goes: a blank wall with sensor noise (nothing of the first frame's appearance).
  cv::Mat other(300, 400, CV_8U, cv::Scalar(128));
  cv::Mat noise(300, 400, CV_8S);
  cv::randn(noise, 0, 3);
  cv::add(other, noise, other, cv::noArray(), CV_8U);
  int frames_to_loss = 0;
  while (!tracker.lost() && frames_to_loss < 5) {
    const TrackStep step = tracker.Track(other);
    ++frames_to_loss;
    if (!step.success) {
      EXPECT_FALSE(step.shape_in_image.AllFinite());
    }
  }
  EXPECT_EQ(frames_to_loss, 1);  // noticed on the first frame without the face
  EXPECT_TRUE(tracker.lost());
  // It comes back moved; a detector (here: the truth, 2 px off) hands the points over.
  const Affine2d moved = testing::Similarity(centre, 3.0, 1.0, {12, -7});
  const cv::Mat back = testing::Warp(texture, moved);
  Shape detected = Apply(moved, first);
  for (int i = 0; i < landmarks::kNumPoints; ++i) detected[i] += Eigen::Vector2d(1.5, -1.0);
  const TrackStep re = tracker.Reacquire(back, detected);
  EXPECT_TRUE(re.success);
  EXPECT_FALSE(tracker.lost());
  // The first-frame templates pull the handed-over points back onto the true ones.
  TrackStep step;
  for (int k = 0; k < 3; ++k) step = tracker.Track(back);
  ASSERT_TRUE(step.success);
  EXPECT_LT(landmarks::NormalizedMeanError(step.shape_in_image, Apply(moved, first)), 0.01);
}

// Bias-corrected fits: a fit that disagrees with the given points by a constant offset (another
// annotation convention) is shifted back onto the given convention, while a point the fit sees
// moved still moves in the target; without the correction the target is the fit itself. SetShape
// moves the points, and tracking continues from there.
TEST(BlockTracker, FitTargetKeepsGivenConventionAndSetShapeMoves) {
  const cv::Mat frame = testing::Texture(480, 360, 21, 2.0, /*bgr=*/true);
  const Shape first = testing::GridShape(Eigen::Vector2d(240, 180), 18.0);
  const double iod = first.InterOcularDistance();
  Shape fit = first;  // the fit's style: every point 0.05 IOD to the right
  for (auto& p : fit.points) p += Eigen::Vector2d(0.05 * iod, 0.0);
  for (bool enabled : {true, false}) {
    BlockTrackerOptions o = GridOptions();
    o.refit_bias.enabled = enabled;
    o.refit_bias.follow_rate = 0;  // the offset fixed after the first fits (following: below)
    BlockTracker tracker(o);
    tracker.Start(frame, first);
    Shape target;
    for (int k = 0; k < o.refit_bias.average_refits; ++k) {
      ASSERT_TRUE(tracker.Track(frame).success);
      target = tracker.FitTarget(fit);
    }
    const double dead = o.refit_bias.dead_zone_iod;
    EXPECT_NEAR(landmarks::NormalizedMeanError(target, first), enabled ? dead : 0.05, 0.003);
    // The fit now says one point is 0.08 IOD farther right (within the part tolerance): the target
    // follows.
    Shape moved_fit = fit;
    const int i = landmarks::kNoseBottom;
    moved_fit[i] += Eigen::Vector2d(0.08 * iod, 0.0);
    ASSERT_TRUE(tracker.Track(frame).success);
    target = tracker.FitTarget(moved_fit);
    EXPECT_NEAR(target[i].x(), first[i].x() + 0.08 * iod + (enabled ? dead : 0.05) * iod, 0.01 * iod);
    // SetShape puts the point there; the next frame keeps it (its template restarted there) up
    // to the first-frame template's re-anchoring radius (the texture here did not move).
    Shape set = tracker.last_shape_in_image();
    set[i] = target[i];
    tracker.SetShape(frame, set);
    EXPECT_NEAR(tracker.last_shape_in_image()[i].x(), target[i].x(), 1e-9);
    const TrackStep step = tracker.Track(frame);
    ASSERT_TRUE(step.success);
    EXPECT_NEAR(step.shape_in_image[i].x(), target[i].x(), o.anchor_radius + 0.6);
  }
  // A re-acquisition (the detector's points, i.e. the fit's convention) keeps the offset: the
  // next fit's target is the given convention again, not the detector's points.
  {
    BlockTrackerOptions o = GridOptions();
    o.refit_bias.follow_rate = 0;
    // Farther than the first-frame template's re-anchoring radius, so the tracker stays on the
    // re-detected points.
    Shape far_fit = first;
    for (auto& p : far_fit.points) p += Eigen::Vector2d(0.15 * iod, 0.0);
    ASSERT_GT(0.15 * iod, o.anchor_radius + 2.0);
    BlockTracker tracker(o);
    tracker.Start(frame, first);
    for (int k = 0; k < o.refit_bias.average_refits; ++k) {
      ASSERT_TRUE(tracker.Track(frame).success);
      tracker.FitTarget(far_fit);
    }
    tracker.MarkLost();
    ASSERT_TRUE(tracker.Reacquire(frame, far_fit).success);
    ASSERT_TRUE(tracker.Track(frame).success);
    EXPECT_NEAR(landmarks::NormalizedMeanError(tracker.last_shape_in_image(), far_fit), 0.0, 0.01);
    const Shape target = tracker.FitTarget(far_fit);
    EXPECT_NEAR(landmarks::NormalizedMeanError(target, first), o.refit_bias.dead_zone_iod, 0.003);
  }
  // Following (the default rate): the texture did not move, so every block matches its
  // first-frame template exactly and the tracker's point is the given one; a fit that moves one
  // point by 0.08 IOD moves the target by only (1 - follow_rate) of it, and each further such fit
  // by (1 - follow_rate) of the rest: the offset takes up the fit's new error.
  BlockTrackerOptions o = GridOptions();
  const double rate = o.refit_bias.follow_rate;
  ASSERT_GT(rate, 0.0);
  BlockTracker tracker(o);
  tracker.Start(frame, first);
  for (int k = 0; k < o.refit_bias.average_refits; ++k) {
    ASSERT_TRUE(tracker.Track(frame).success);
    tracker.FitTarget(fit);
  }
  Shape moved_fit = fit;
  const int i = landmarks::kNoseBottom;
  moved_fit[i] += Eigen::Vector2d(0.08 * iod, 0.0);
  const double dead = o.refit_bias.dead_zone_iod * iod;
  double expected_shift = 0.08 * iod;
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(tracker.Track(frame).success);
    const double now = tracker.last_shape_in_image()[i].x();
    const Shape target = tracker.FitTarget(moved_fit);
    expected_shift *= 1.0 - rate;
    // Offset fit -> tracker after the update, shrunk by the dead zone (RefitBiasOptions).
    EXPECT_NEAR(target[i].x(), first[i].x() + expected_shift + dead, 0.003 * iod) << "fit " << k;
    EXPECT_NEAR(now, first[i].x(), 0.003 * iod);
  }
}

TEST(BlockTracker, StartRejectsBadPoints) {
  const cv::Mat img = testing::Texture(200, 150, 23);
  BlockTracker tracker(GridOptions());
  Shape s = testing::GridShape({100, 75}, 10.0);
  Shape outside = s;
  outside[7] = Eigen::Vector2d(250, 20);
  try {
    tracker.Start(img, outside);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("point 7"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outside"), std::string::npos) << e.what();
  }
  Shape nan = s;
  nan[3].x() = std::nan("");
  EXPECT_THROW(tracker.Start(img, nan), Error);
  Shape same = s;
  same[landmarks::kInnerEyeCornerRight] = same[landmarks::kInnerEyeCornerLeft];
  EXPECT_THROW(tracker.Start(img, same), Error);
  EXPECT_THROW(tracker.Start(cv::Mat(), s), Error);
  tracker.Start(img, s);
  EXPECT_THROW(tracker.Track(testing::Texture(100, 100, 1)), Error);  // size changed
}

TEST(BlockTrackerOptions, CheckNamesField) {
  BlockTrackerOptions o;
  o.anchor_radius = 100;
  try {
    o.Check();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("anchor radius"), std::string::npos);
  }
  o = {};
  o.match.block = 4;
  EXPECT_THROW(BlockTracker{o}, Error);
  for (double bad : {-0.01, std::nan("")}) {
    o = {};
    o.max_frame_stab_scale_step = bad;
    try {
      o.Check();
      FAIL() << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("max_frame_stab_scale_step"), std::string::npos);
    }
  }
}

// The two inner eye corners give the stabilising scale, and they mislead it (a blink moves
// them: on the annotated slice's frame 756 the scale jumped ~20 % and the chin's block slid
// 0.5 IOD, tests/tracking/track_real_test.cc). A still texture; in one frame the neighbourhoods
// of both corners show the texture scaled by 1.15 about their midpoint: the stabilising scale
// moves from the last frame's by at most max_frame_stab_scale_step, where without the bound the
// corners' matches move it farther.
TEST(BlockTracker, TheStabilisingScaleMovesBoundedFromFrameToFrame) {
  const cv::Mat texture = testing::Texture(480, 360, 33, 2.0);
  const Eigen::Vector2d centre(240, 180);
  const Shape first = testing::GridShape(centre, 18.0);
  const Eigen::Vector2d a = first[landmarks::kInnerEyeCornerLeft];
  const Eigen::Vector2d b = first[landmarks::kInnerEyeCornerRight];
  const Affine2d spread = testing::Similarity(0.5 * (a + b), 0.0, 1.15, {0, 0});
  const cv::Mat scaled = testing::Warp(texture, spread);
  cv::Mat mask(texture.size(), CV_8U, cv::Scalar(0));
  for (const Eigen::Vector2d& corner : {Apply(spread, a), Apply(spread, b)}) {
    const cv::Point c(static_cast<int>(std::lround(corner.x())), static_cast<int>(std::lround(corner.y())));
    cv::circle(mask, c, 14, cv::Scalar(255), cv::FILLED);
  }
  cv::Mat misled = texture.clone();
  scaled.copyTo(misled, mask);
  const auto scale_step = [&](double bound) {
    BlockTrackerOptions o = GridOptions();
    o.max_frame_stab_scale_step = bound;
    BlockTracker tracker(o);
    tracker.Start(texture, first);
    double last = 1.0;
    for (int k = 1; k < 4; ++k) {
      const TrackStep step = tracker.Track(texture);
      EXPECT_TRUE(step.success);
      last = std::sqrt(std::abs(step.stabilized_from_image.leftCols<2>().determinant()));
      EXPECT_NEAR(last, 1.0, 1e-3);  // a still frame is the first frame
    }
    const TrackStep step = tracker.Track(misled);
    EXPECT_TRUE(step.success);
    const double now = std::sqrt(std::abs(step.stabilized_from_image.leftCols<2>().determinant()));
    return std::max(now / last, last / now) - 1.0;
  };
  const double bound = BlockTrackerOptions{}.max_frame_stab_scale_step;
  const double bounded = scale_step(bound), unbounded = scale_step(0.0);
  std::printf("stabilising scale's change in the misleading frame: %.2f %% bounded, %.2f %% not\n",
              100 * bounded, 100 * unbounded);
  EXPECT_LE(bounded, bound + 1e-9);
  EXPECT_GT(unbounded, bound + 0.01);
}

TEST(SimilarityFromTwoPoints, InvertsAKnownSimilarity) {
  const Eigen::Vector2d a(10, 20), b(50, 25);
  const Affine2d motion = testing::Similarity({30, 30}, 12.0, 1.1, {5, -3});
  const Affine2d back = SimilarityFromTwoPoints(Apply(motion, a), Apply(motion, b), a, b, true);
  const Affine2d id = landmarks::Compose(back, motion);
  EXPECT_LT((id - landmarks::IdentityAffine()).norm(), 1e-9);
  const Affine2d rigid = SimilarityFromTwoPoints(Apply(motion, a), Apply(motion, b), a, b, false);
  EXPECT_NEAR(rigid.leftCols<2>().determinant(), 1.0, 1e-9);
}

}  // namespace
}  // namespace expcap::tracking
