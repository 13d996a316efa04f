// The per-frame dlib baseline: the 68-point shape predictor on every frame of a video, with the
// HOG face detector run only when the face is lost (and optionally every N frames). It is the
// reference track for the real clips and the baseline the block-matching tracker (paper 6.1
// step 3) is compared against.
#pragma once

#include <cstdint>

#include "expcap/base/progress.h"
#include "expcap/capture/frame_source.h"
#include "expcap/landmarks/shape.h"
#include "expcap/tracking/face_detector.h"

namespace expcap::tracking {

struct DlibTrackOptions {
  // Run the detector every this many frames even when the face is not lost (0: only when lost).
  int redetect_every = 0;
  // A refit counts as lost when the box of its points overlaps the previous one by less than
  // this IoU, or when its inter-ocular distance changes by more than `max_scale_change` (ratio-1).
  double min_box_iou = 0.4;
  double max_scale_change = 0.3;
  // The shape predictor returns a shape even on background, so a refit is also checked against
  // the colour model of paper 6.1 step 1, learned from the face at each detection: when less
  // than `min_skin_fraction` of the central part of the face box is skin, the face is lost.
  // Not applied to gray frames.
  bool verify_skin = true;
  double min_skin_fraction = 0.3;
  // Stop after this many frames (-1: whole source).
  int64_t max_frames = -1;
  // Depth (IOD units) below which a contour crossing is not counted (FindContourCrossings): the
  // same check as the block tracker's (TrackVideoOptions::contour_tolerance_iod), so the counts
  // compare.
  double contour_tolerance_iod = 0.02;
  void Check() const;  // Throws expcap::Error naming the offending field.
};

struct DlibTrackStats {
  int64_t frames = 0;        // frames read
  int64_t detections = 0;    // frames on which the HOG detector ran
  int64_t refits = 0;        // predictor-only refits tried (a rejected one is followed by detection)
  int64_t face_found = 0;    // frames with success = true
  // Frames whose points have a part contour crossing itself or another part
  // (landmarks/shape_checks.h); counted, not changed: this is the baseline.
  int64_t crossing_frames = 0;
  double detect_ms = 0.0;    // total wall time in detection (detector + predictor), ms
  double refit_ms = 0.0;     // total wall time in predictor-only refits, ms
};

// Tracks every frame of `source`. Points are whole pixels, as dlib's shape_predictor gives them.
// Frames without a face get success = false and NaN points.
// Confidence is 1 on success (dlib gives no calibrated per-frame confidence), 0 otherwise.
// Metadata: source path, fps, size, generator "expcap dlib", settings. Progress: frames done of
// the container's frame count (-1 when unknown). Throws expcap::Error from the source.
landmarks::ShapeSequence DlibTrackVideo(capture::FrameSource& source, FaceLandmarkDetector& detector,
                                        const DlibTrackOptions& options = {},
                                        ProgressFn progress = {}, DlibTrackStats* stats = nullptr);

}  // namespace expcap::tracking
