// Tracking a whole video with the block-matching tracker (paper 6.1): frames are streamed from a
// FrameSource one at a time, and TrackVideoStreaming hands each 59-point record on as soon as it
// is made, so memory does not grow with the video (TrackVideo collects the records in memory),
// the face is segmented by colour (6.1 step 1, capture/skin_segmentation.h) to notice when it is
// gone, and a lost face is re-detected every few frames and handed back to the tracker.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>

#include "expcap/base/progress.h"
#include "expcap/capture/frame_source.h"
#include "expcap/landmarks/shape.h"
#include "expcap/tracking/block_tracker.h"
#include "expcap/tracking/point_fusion.h"

namespace expcap::tracking {

// What given first points (TrackVideo's first_shape_in_image, `expcap track --init FILE`) mark.
// It decides how far the blocks are trusted against the fit (tracking/README.md, "Given points:
// features or skin").
enum class GivenPoints {
  // Where the features look to be: the eye corners, the lid margins, the lips' edges, the brows,
  // the jaw's outline, as people and dlib's model mark them. Such a point slides over the skin as
  // the face moves (the chin along the jaw's outline when the mouth opens), and a block tracks the
  // skin, so after the fit's offset from the given convention is learned (RefitBiasOptions:
  // the first average_refits fits) the fit corrects the blocks as with --init auto. Measured
  // (session 12) on the annotated slice from dlib's first-frame points, as given and with each
  // point moved by a random 1-4 % IOD (another convention): 1.17-1.19 % (skin rules 1.28-1.57 %,
  // the chin alone 2.75 against 6.39 %); the 7 real clips from their first frame so moved, against
  // dlib per frame with each point's median offset removed: 0.67-1.24 % mean and no frame over
  // 10 % (skin rules 1.18-2.09 %, 6 frames over 10 % on lp_d6).
  kFeatures,
  // Material points of the skin: markers drawn on the face, or a generated clip's truth (the
  // texture under each point moves with it: samples/, `expcap synth`). Where a point's block still
  // matches its first-frame template, the fit's disagreement is taken for the fit's error: its
  // offset follows it (RefitBiasOptions::follow_rate), the fusion ignores the first
  // given_points_dead_zone_iod of it, and a fit's point that looks less like the first frame than
  // the blocks' is left out (skin_fit_ncc_margin). Generated clips from their true first frame
  // (session 12, bench/compare.sh): photographed faces with blinks and talking 0.98 % (as
  // features: 1.46 %), with 20-degree turns too 1.44 % (3.12 %), drawn faces with turns 1.44 %
  // (3.82 %).
  kSkin,
};

struct TrackVideoOptions {
  BlockTrackerOptions tracker;
  // What given first points mark; not used with detected ones (--init auto, which are dlib's
  // features in its own convention).
  GivenPoints given_points = GivenPoints::kFeatures;
  // Colour segmentation (6.1 step 1) every this many frames (0: off). A frame whose segmentation
  // finds no face, or whose tracked eye corners fall outside the face mask, is lost. Off by
  // default: it cost more than the block matching (0.5-1.4 ms/frame, perf on the annotated
  // slice) and the match scores already notice a face that leaves (tests/cli FaceLeavesAndReturns).
  int segment_every = 0;
  // While lost, the re-detector runs every this many frames (1: every frame).
  int redetect_every = 3;
  // Correction by an independent fit: every this many frames (0: off) the refitter (dlib's shape
  // predictor in the face box) fits the frame, and the fit is fused with the tracked points
  // (point_fusion.h): the blocks give the motion, the fit removes the drift. Every frame by
  // default: annotated dev slice (bench/README.md, sub-pixel fits) 1.175 % every frame, 1.35 %
  // every 2nd, 1.55 % every 4th (dlib every frame 1.32 %, its sub-pixel cascade alone 1.22 %),
  // and fits every 2nd frame leave a sawtooth (jitter above dlib's).
  int refit_every = 1;
  // ... and also on a frame whose mean match confidence fell this much below its running mean.
  double refit_confidence_drop = 0.05;
  PointFusionOptions fusion;
  // With given skin points (GivenPoints::kSkin) the fusion ignores the first this
  // many IOD of each disagreement (PointFusionOptions::dead_zone_iod): dlib's expression-dependent
  // error on top of the learned offset (RefitBiasOptions::follow_rate) is not imported, drift
  // beyond it still is corrected. Measured with the offset following (session 6): 0.02 / 0.025 /
  // 0.03 / 0.05 IOD: generated clips 2.33 / 2.58 / 2.69 / 2.91 %, the annotated slice from
  // dlib's first-frame points 1.60 / 1.64 / 1.76 / 2.07 %, in-memory TrackSynthetic worst frame
  // 6.19 / 3.83 / 7.02 / 5.05 % (its bound is 5 %: the worst frame is chaotic in the options).
  // Session 7: the dead zone applies only to the points whose first-frame template matches them
  // with NCC >= RefitBiasOptions::follow_min_ncc on the frame (the point looks as it did when it
  // was given, so a disagreement within the zone is the fit's error); elsewhere the block is not
  // known good and the fit corrects it fully. The annotated slice from dlib's first-frame points
  // 1.588 -> 1.418 %; the 7 real clips in the same path closer to dlib per frame on all 7 (e.g.
  // lp_d3 2.53 -> 1.89 %), no new frame > 10 %; but the generated clips 2.26 -> 2.33 % and
  // TrackSynthetic 0.463 -> 0.580 % mean (their texture moves rigidly with each point, so their
  // blocks are better than real skin's; tracking/README.md).
  double given_points_dead_zone_iod = 0.025;
  // Given skin points only: a fit's point (in the track's convention) where the point's
  // first-frame template matches by more than this much less NCC than at the blocks' point is
  // left out of that frame's fusion: on skin the first frame's look marks the point, so the fit
  // that looks less like it is the one that is off (dlib's brows on the upper lids of a generated
  // surprise). Negative: off. Session 10 measured it on every kind of given point and dropped it:
  // generated 2.33 -> 1.46 %, but the annotated slice from --init auto 1.158 -> 3.008 %, from
  // given points 1.569 -> 1.904 % (on a real face a feature slides over the skin, and the block
  // sits on its first template's local maximum by construction). tracking/README.md, session 12.
  double skin_fit_ncc_margin = 0.02;
  // Contour check on every tracked frame (landmarks/shape_checks.h): crossings shallower than
  // this (IOD units; about how far one point must move to undo it) are not folds. 0.02 IOD is
  // 1 px on a 50 px face: generated faces that small have sub-pixel kinks at the cupid's bow from
  // the blocks alone, which an exact check marked failed; a folded eye or mouth crosses deeper.
  double contour_tolerance_iod = 0.02;
  // 2: each periodic fit (refit_every) is started on a second thread while the blocks track the
  // same frame, from the last points moved with the eye corners, and kept when its face box is
  // the blocks' one (else redone after them: TrackVideoStats::refits_redone); 1: one after the
  // other on the caller's thread. The track is the same either way.
  int threads = 2;
  // A fit started from the predicted points is kept when each edge of its face box is within
  // this many IOD of the box from the blocks' points (0: only the same whole-pixel box). 0.03:
  // annotated slice 1.164 % (141 of 999 fits redone), cap12 0.93 % / worst 2.57 % vs dlib per
  // frame (738 of 1293 redone), lp_d14 0.69 % / 3.01 % (192 of 518); 0.05: 1.162 % (40), cap12
  // worst frame 6.43 % (385), lp_d14 0.69 % (92); 0 (exact): 1.164 % but 954 of 999 redone; the
  // predicted box always: lp_d14 worst frame 10.4 %.
  double fit_box_tolerance_iod = 0.03;
  // The fit's box is held while every edge of the face box of the points it is fitted from stays
  // within this many IOD of it (0: a new box whenever the points' whole-pixel box changes). dlib's
  // points follow their box, so a box that moves by a pixel with the blocks' noise moves the fit
  // (and the fused points) with it; held, a still face's fits differ only by the image. 0.03:
  // jitter on the real clips' still stretches (vs dlib per frame on the same frames) cap13
  // 0.248 -> 0.231 % (dlib 0.242 %), cap12 0.241 -> 0.216 %, lp_d3 0.207 -> 0.181 %, lp_d6 0.320 ->
  // 0.277 %, the annotated slice 1.163 -> 1.158 % (tracking/README.md, session 9); 0.02: cap13
  // 0.236 %, slice 1.161 %. Not with given skin points (GivenPoints::kSkin: their fit offset
  // follows, and chases each new box's step: the slice from given points 1.403 -> 1.572 %).
  double fit_box_hold_iod = 0.03;
  int64_t max_frames = -1;  // stop after this many frames (-1: whole source)
  void Check() const;       // throws expcap::Error naming the bad field
};

struct TrackVideoStats {
  int64_t frames = 0;          // frames read
  int64_t tracked = 0;         // frames with success = true
  int64_t lost = 0;            // frames with success = false
  int64_t reacquisitions = 0;  // times a lost face was found again
  int64_t redetections = 0;    // re-detector calls
  int64_t segment_lost = 0;    // frames the segmentation declared lost
  int64_t refits = 0;          // refitter calls
  int64_t refits_on_drop = 0;  // frames whose confidence drop asked for a fit
  // Periodic fits started from the predicted points whose face box differed from the blocks'
  // (options.threads): redone from the blocks' points, after them (of `refits`).
  int64_t refits_redone = 0;
  // Contour check on every tracked frame (landmarks/shape_checks.h: a part contour crossing
  // itself or another part is a shape no face has): frames whose shape crossed, of them those
  // repaired (written with the fit's points, or the blocks' when the fit crossed), and those
  // marked failed (success = false: no sound shape; also a crossing first shape). A crossing
  // shape is never written as good.
  int64_t crossing_frames = 0;
  int64_t crossing_repaired = 0;
  int64_t crossing_marked = 0;
  bool segmentation_used = false;
  double track_ms = 0, segment_ms = 0, redetect_ms = 0, refit_ms = 0;  // wall time per stage, total, ms
};

// Finds the face's 59 points in a frame (8-bit BGR), or nullopt: the re-detector, kept abstract so
// the tracker does not depend on it. `last_in_image` is the track's last shape when the face was
// lost (nullopt on the first frame): normally FaceLandmarkDetector::DetectNear(bgr,
// DlibBoxFromShape(*last_in_image)), else DetectLargest.
using Redetector = std::function<std::optional<landmarks::Shape>(
    const cv::Mat& bgr, const std::optional<landmarks::Shape>& last_in_image)>;
// Fits the face's 59 points in a frame from a face box in the convention of dlib's detector
// (image pixels; the tracker makes it with DlibBoxFromShape from its points and holds it while
// they stay near, TrackVideoOptions::fit_box_hold_iod), or nullopt: normally
// FaceLandmarkDetector::Refit(bgr, box).shape_in_image. It must depend on nothing but the image
// and the box: the tracker reuses a fit started from a predicted box when the blocks' box is
// (nearly) the same. With TrackVideoOptions::threads = 2 it is called on a second thread while
// the block tracker runs (never concurrently with itself or the Redetector): it must not share
// unsynchronised state with the observer or the progress callback.
using Refitter = std::function<std::optional<landmarks::Shape>(const cv::Mat& bgr,
                                                               const cv::Rect& box_in_image)>;
// Called for every frame with its record, in order (for an overlay video, a live view...).
using FrameObserver =
    std::function<void(const capture::Frame& frame, const landmarks::FrameRecord& record)>;

// Metadata of a track of `source`: its path, fps and frame size (generator and settings are the
// caller's).
landmarks::SequenceMetadata TrackMetadata(const capture::SourceInfo& info);

// Tracks `source` as TrackVideo does, but keeps nothing per frame: every record goes to `observer`
// (required; e.g. streaming writers, landmarks/formats.h) in frame order, so memory stays flat
// with video length. A frame's record is handed over while the next frame is tracked (with
// threads = 2 while the Refitter runs on the other lane; the last one before returning), always on
// the calling thread. An exception from `observer` stops tracking and propagates.
TrackVideoStats TrackVideoStreaming(capture::FrameSource& source,
                                    const std::optional<landmarks::Shape>& first_shape_in_image,
                                    const Redetector& redetect, const TrackVideoOptions& options,
                                    const FrameObserver& observer, ProgressFn progress = {},
                                    const Refitter& refit = {});

// Tracks `source` from `first_shape_in_image` (the first frame's points; if nullopt, `redetect`
// finds them, and no face is an Error naming the video). Throws expcap::Error for bad initial
// points, a source failure, or no frame at all. Progress: frames done of the container's count.
// The result's metadata has source, fps and size; the caller fills generator and settings.
landmarks::ShapeSequence TrackVideo(capture::FrameSource& source,
                                    const std::optional<landmarks::Shape>& first_shape_in_image,
                                    const Redetector& redetect, const TrackVideoOptions& options,
                                    const FrameObserver& observer = {}, ProgressFn progress = {},
                                    TrackVideoStats* stats = nullptr, const Refitter& refit = {});

}  // namespace expcap::tracking
