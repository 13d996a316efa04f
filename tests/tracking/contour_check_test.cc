// The contour check of TrackVideoStreaming (landmarks/shape_checks.h on every frame): on a
// generated face with exact truth, a refitter that folds the mouth on some frames, or on all,
// and folded first points. Whatever goes in, no frame is written as good with a part contour
// crossing itself or another part, and the sound frames stay on the truth.
#include <gtest/gtest.h>

#include "expcap/landmarks/shape_checks.h"
#include "expcap/samples/synthetic.h"
#include "expcap/tracking/track_video.h"
#include "synthetic_source.h"

namespace expcap::tracking {
namespace {

namespace lm = expcap::landmarks;

samples::ClipGenerator Clip() {
  samples::ClipOptions o;
  o.expression = samples::Expression::kHappiness;
  o.width = 320;
  o.height = 240;
  o.iod_px = 70;
  o.frames = 24;
  o.head.translation_px = 8;
  o.head.rotation_deg = 3;
  o.seed = 17;
  return samples::ClipGenerator(samples::MakePerson(2, 77), o);
}

// The mouth's outer contour with two opposite points swapped: it crosses itself.
lm::Shape FoldMouth(lm::Shape s) {
  const auto mouth = lm::PartPoints(lm::Part::kMouth);
  std::swap(s[mouth[1]], s[mouth[mouth.size() / 2 + 1]]);
  return s;
}

struct TrackRun {
  lm::ShapeSequence track;
  TrackVideoStats stats;
};

TrackRun TrackWith(const samples::ClipGenerator& gen, const lm::Shape& first, const Refitter& refit,
                   const TrackVideoOptions& options = {}) {
  testing::GeneratorSource source(gen);
  TrackRun r;
  r.track = TrackVideo(source, first, {}, options, {}, {}, &r.stats, refit);
  return r;
}

// Every frame written as good has sound contours; returns the mean NME of those frames.
double CheckWritten(const TrackRun& r, const samples::ClipGenerator& gen) {
  double sum = 0.0;
  int n = 0;
  for (const lm::FrameRecord& f : r.track.frames) {
    if (!f.success) continue;
    EXPECT_TRUE(lm::FindContourCrossings(f.shape).empty()) << "frame " << f.frame_index;
    sum += lm::NormalizedMeanError(f.shape, gen.TruthInImage(static_cast<int>(f.frame_index)));
    ++n;
  }
  return n > 0 ? sum / n : 0.0;
}

TEST(ContourCheck, FoldedFitsAreNeverWrittenAndTheBlocksRepairThem) {
  const samples::ClipGenerator gen = Clip();
  ASSERT_FALSE(lm::FindContourCrossings(FoldMouth(gen.TruthInImage(0))).empty());
  // Truth as the fit, folded on frames 8-10.
  int calls = 0;
  const Refitter refit = [&](const cv::Mat&, const cv::Rect&) -> std::optional<lm::Shape> {
    const int k = ++calls;  // fits run every frame: call k is frame k
    const lm::Shape truth = gen.TruthInImage(k);
    return k >= 8 && k <= 10 ? FoldMouth(truth) : truth;
  };
  // Given points as features (the default): the fit's offset is fixed after the first fits. (As
  // skin points, GivenPoints::kSkin, the offset that follows the fit where the blocks match their
  // first frame absorbs part of the fold on one of the three frames; this test is about the
  // repair of the ones that reach the track.)
  const TrackRun r = TrackWith(gen, gen.TruthInImage(0), refit);
  ASSERT_EQ(static_cast<int>(r.track.frames.size()), gen.num_frames());
  EXPECT_EQ(calls, gen.num_frames() - 1);
  EXPECT_GE(r.stats.crossing_frames, 3);
  EXPECT_EQ(r.stats.crossing_marked, 0);
  EXPECT_EQ(r.stats.crossing_repaired, r.stats.crossing_frames);
  for (const lm::FrameRecord& f : r.track.frames) EXPECT_TRUE(f.success) << f.frame_index;
  EXPECT_LT(CheckWritten(r, gen), 0.02);
}

TEST(ContourCheck, NoSoundShapeMeansFailedFramesNotFoldedOnes) {
  const samples::ClipGenerator gen = Clip();
  int calls = 0;
  const Refitter refit = [&](const cv::Mat&, const cv::Rect&) -> std::optional<lm::Shape> {
    return FoldMouth(gen.TruthInImage(++calls));
  };
  // Folded first points: without the shape model the blocks follow them, the fits are folded
  // too: no sound shape on any frame.
  TrackVideoOptions blocks_follow;
  blocks_follow.tracker.shape_tolerance_iod = 0;
  const TrackRun r = TrackWith(gen, FoldMouth(gen.TruthInImage(0)), refit, blocks_follow);
  ASSERT_EQ(static_cast<int>(r.track.frames.size()), gen.num_frames());
  EXPECT_EQ(r.stats.crossing_marked, gen.num_frames());  // the first frame included
  for (const lm::FrameRecord& f : r.track.frames) EXPECT_FALSE(f.success) << f.frame_index;
  CheckWritten(r, gen);
  // With the shape model (the default) the blocks' points are bounded to a face: they unfold,
  // the frames are repaired from them, and still no folded shape is written.
  calls = 0;
  const TrackRun m = TrackWith(gen, FoldMouth(gen.TruthInImage(0)), refit);
  EXPECT_EQ(m.stats.crossing_marked, 1);  // the folded first points
  for (const lm::FrameRecord& f : m.track.frames) {
    EXPECT_EQ(f.success, f.frame_index > 0) << f.frame_index;
  }
  EXPECT_LT(CheckWritten(m, gen), 0.05);
}

TEST(ContourCheck, SoundTrackIsLeftAlone) {
  const samples::ClipGenerator gen = Clip();
  int calls = 0;
  const Refitter refit = [&](const cv::Mat&, const cv::Rect&) -> std::optional<lm::Shape> {
    return gen.TruthInImage(++calls);
  };
  const TrackRun r = TrackWith(gen, gen.TruthInImage(0), refit);
  EXPECT_EQ(r.stats.crossing_frames, 0);
  EXPECT_EQ(r.stats.tracked, gen.num_frames());
  EXPECT_LT(CheckWritten(r, gen), 0.02);
}

}  // namespace
}  // namespace expcap::tracking
