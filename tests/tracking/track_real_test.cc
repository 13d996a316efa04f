// The tracker on a real recording (shared data, skipped when absent): --init auto, then every frame
// compared with dlib's per-frame fit (DlibTrackVideo), the only reference these clips have.
// Threshold: dlib itself is ~1.6 % IOD from hand annotations on talking faces, so two good
// trackers can disagree by about twice that; we measured 2.0 % mean, 3.1 % p95 over the whole of
// cap13_edit2 (bench/README.md) and require mean < 3 % and under 2 % of frames beyond 10 %.
#include <gtest/gtest.h>

#include <cstdio>

#include "expcap/capture/video_reader.h"
#include "expcap/landmarks/compare.h"
#include "expcap/tracking/dlib_tracker.h"
#include "expcap/tracking/face_detector.h"
#include "expcap/tracking/track_video.h"
#include "test_support.h"

namespace expcap::tracking {
namespace {

TEST(TrackReal, Cap13AgreesWithDlibPerFrame) {
  EXPCAP_REQUIRE_SHARED_DATA("videos/cap13_edit2.mp4");
  const auto video = expcap::testing::SharedDataDir() / "videos/cap13_edit2.mp4";
  constexpr int64_t kFrames = 300;
  FaceLandmarkDetector detector;
  TrackVideoOptions options;
  options.max_frames = kFrames;
  auto source = capture::VideoReader::Open(video);
  TrackVideoStats stats;
  const landmarks::ShapeSequence track = TrackVideo(
      *source, std::nullopt,
      [&](const cv::Mat& bgr) -> std::optional<landmarks::Shape> {
        const auto d = detector.DetectLargest(bgr);
        if (!d) return std::nullopt;
        return d->shape_in_image;
      },
      options, {}, {}, &stats,
      [&](const cv::Mat& bgr, const landmarks::Shape& current) -> std::optional<landmarks::Shape> {
        return detector.Refit(bgr, DlibBoxFromShape(current)).shape_in_image;
      });
  ASSERT_EQ(static_cast<int64_t>(track.frames.size()), kFrames);
  auto again = capture::VideoReader::Open(video);
  DlibTrackOptions dlib_options;
  dlib_options.max_frames = kFrames;
  const landmarks::ShapeSequence reference = DlibTrackVideo(*again, detector, dlib_options);
  const landmarks::CompareResult cmp = landmarks::CompareSequences(track, reference);
  std::printf("cap13 first %lld frames vs dlib: mean %.2f %%, median %.2f %%, p95 %.2f %%, "
              "max %.2f %%, over 10 %%: %.2f %%, lost %lld\n",
              static_cast<long long>(kFrames), 100 * cmp.mean_nme, 100 * cmp.median_nme,
              100 * cmp.p95_nme, 100 * cmp.worst_nme, 100 * cmp.fraction_over_threshold,
              static_cast<long long>(stats.lost));
  EXPECT_LT(cmp.mean_nme, 0.03);
  EXPECT_LT(cmp.fraction_over_threshold, 0.02);
  EXPECT_EQ(stats.lost, 0);
}

}  // namespace
}  // namespace expcap::tracking
