#include "expcap/tracking/track_video.h"

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "expcap/base/error.h"
#include "expcap/base/two_lanes.h"
#include "expcap/capture/skin_segmentation.h"
#include "expcap/landmarks/shape_checks.h"
#include "expcap/tracking/face_detector.h"
#include "expcap/tracking/point_fusion.h"

namespace expcap::tracking {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// The face outline for learning the skin model: jaw contour closed over the brows (image px).
std::vector<cv::Point2f> FacePolygon(const landmarks::Shape& s) {
  std::vector<cv::Point2f> poly;
  for (int i : landmarks::PartPoints(landmarks::Part::kJaw)) {
    poly.emplace_back(static_cast<float>(s[i].x()), static_cast<float>(s[i].y()));
  }
  for (landmarks::Part part : {landmarks::Part::kBrowRight, landmarks::Part::kBrowLeft}) {
    const auto idx = landmarks::PartPoints(part);
    for (auto it = idx.rbegin(); it != idx.rend(); ++it) {
      poly.emplace_back(static_cast<float>(s[*it].x()), static_cast<float>(s[*it].y()));
    }
  }
  return poly;
}

cv::Rect BoxOf(const landmarks::Shape& s, const cv::Size& size) {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const auto& p : s.points) {
    x0 = std::min(x0, p.x());
    y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x());
    y1 = std::max(y1, p.y());
  }
  cv::Rect box(static_cast<int>(x0), static_cast<int>(y0), static_cast<int>(x1 - x0) + 1,
               static_cast<int>(y1 - y0) + 1);
  return box & cv::Rect(0, 0, size.width, size.height);
}

bool InsideMask(const cv::Mat& mask, const Eigen::Vector2d& p) {
  const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
  if (x < 0 || y < 0 || x >= mask.cols || y >= mask.rows) return false;
  return mask.at<uint8_t>(y, x) != 0;
}

// Whether two boxes give the Refitter nearly the same start: every edge within `tolerance_px`.
bool EdgesWithin(const cv::Rect& p, const cv::Rect& q, double tolerance_px) {
  return std::abs(p.x - q.x) <= tolerance_px && std::abs(p.y - q.y) <= tolerance_px &&
         std::abs(p.br().x - q.br().x) <= tolerance_px &&
         std::abs(p.br().y - q.br().y) <= tolerance_px;
}

// The box the fits start from (TrackVideoOptions::fit_box_hold_iod): the last one used, held while
// the face box of the points stays within the hold; nullopt when the points give no box (not
// finite, eyes coinciding: no fit).
class FitBox {
 public:
  explicit FitBox(double hold_iod) : hold_iod_(hold_iod) {}
  // The points' own box (DlibBoxFromShape), or nullopt.
  static std::optional<cv::Rect> Of(const landmarks::Shape& shape) {
    try {
      return DlibBoxFromShape(shape);
    } catch (const Error&) {
      return std::nullopt;
    }
  }
  // The box to fit from, for points whose own box is `box` and IOD `iod_px`: the held one while
  // `box` is within the hold of it, else `also` (the early fit's) if `box` is within the hold of
  // that, else `box`.
  std::optional<cv::Rect> Hold(const std::optional<cv::Rect>& box, double iod_px,
                               const std::optional<cv::Rect>& also = std::nullopt) const {
    if (!box) return std::nullopt;
    const double hold_px = hold_iod_ * iod_px;
    if (held_ && EdgesWithin(*held_, *box, hold_px)) return held_;
    if (also && EdgesWithin(*also, *box, hold_px)) return also;
    return box;
  }
  void Use(const std::optional<cv::Rect>& box) { held_ = box; }

 private:
  double hold_iod_;
  std::optional<cv::Rect> held_;
};

landmarks::FrameRecord RecordOf(const capture::Frame& frame, const TrackStep& step) {
  landmarks::FrameRecord r;
  r.frame_index = frame.index;
  r.timestamp_s = frame.timestamp_s;
  r.success = step.success;
  r.confidence = step.confidence;
  r.point_confidence.assign(step.point_confidence.begin(), step.point_confidence.end());
  if (step.success) {
    r.shape = step.shape_in_image;
    r.stabilized_from_image = step.stabilized_from_image;
  }
  return r;
}

}  // namespace

void TrackVideoOptions::Check() const {
  tracker.Check();
  Require(segment_every >= 0, "segment_every must be >= 0, got " + std::to_string(segment_every));
  Require(refit_every >= 0, "refit_every must be >= 0, got " + std::to_string(refit_every));
  fusion.Check();
  Require(given_points_dead_zone_iod >= 0 && given_points_dead_zone_iod < 1.0,
          "given_points_dead_zone_iod must be in [0, 1) IOD, got " +
              std::to_string(given_points_dead_zone_iod));
  Require(std::isfinite(skin_fit_ncc_margin) && skin_fit_ncc_margin < 2.0,
          "skin_fit_ncc_margin must be finite and < 2 (negative: off), got " +
              std::to_string(skin_fit_ncc_margin));
  Require(refit_confidence_drop > 0 && refit_confidence_drop <= 1.0,
          "refit_confidence_drop must be in (0, 1], got " + std::to_string(refit_confidence_drop));
  Require(redetect_every >= 1,
          "redetect_every must be >= 1, got " + std::to_string(redetect_every));
  Require(contour_tolerance_iod >= 0 && contour_tolerance_iod < 0.5,
          "contour_tolerance_iod must be in [0, 0.5) IOD, got " +
              std::to_string(contour_tolerance_iod));
  Require(fit_box_tolerance_iod >= 0 && fit_box_tolerance_iod <= 0.2,
          "fit_box_tolerance_iod must be in [0, 0.2] IOD, got " +
              std::to_string(fit_box_tolerance_iod));
  Require(fit_box_hold_iod >= 0 && fit_box_hold_iod <= 0.2,
          "fit_box_hold_iod must be in [0, 0.2] IOD, got " + std::to_string(fit_box_hold_iod));
  Require(threads == 1 || threads == 2, "threads must be 1 or 2, got " + std::to_string(threads));
  Require(max_frames == -1 || max_frames >= 1,
          "max_frames must be -1 (all) or >= 1, got " + std::to_string(max_frames));
}

landmarks::SequenceMetadata TrackMetadata(const capture::SourceInfo& info) {
  landmarks::SequenceMetadata meta;
  meta.source = info.path;
  meta.fps = info.fps;
  meta.width = info.width;
  meta.height = info.height;
  return meta;
}

landmarks::ShapeSequence TrackVideo(capture::FrameSource& source,
                                    const std::optional<landmarks::Shape>& first_shape_in_image,
                                    const Redetector& redetect, const TrackVideoOptions& options,
                                    const FrameObserver& observer, ProgressFn progress,
                                    TrackVideoStats* stats_out, const Refitter& refit) {
  options.Check();
  const capture::SourceInfo& info = source.info();
  landmarks::ShapeSequence seq;
  seq.meta = TrackMetadata(info);
  if (info.frame_count > 0) seq.frames.reserve(static_cast<size_t>(info.frame_count));
  const FrameObserver collect = [&](const capture::Frame& frame,
                                    const landmarks::FrameRecord& record) {
    if (observer) observer(frame, record);
    seq.frames.push_back(record);
  };
  const TrackVideoStats stats = TrackVideoStreaming(source, first_shape_in_image, redetect,
                                                    options, collect, std::move(progress), refit);
  if (stats_out) *stats_out = stats;
  return seq;
}

TrackVideoStats TrackVideoStreaming(capture::FrameSource& source,
                                    const std::optional<landmarks::Shape>& first_shape_in_image,
                                    const Redetector& redetect, const TrackVideoOptions& options,
                                    const FrameObserver& observer, ProgressFn progress,
                                    const Refitter& refit) {
  options.Check();
  Require(static_cast<bool>(observer), "TrackVideoStreaming: no observer for the records");
  const capture::SourceInfo& info = source.info();
  TrackVideoStats stats;
  const int64_t total =
      options.max_frames > 0 && (info.frame_count < 0 || options.max_frames < info.frame_count)
          ? options.max_frames
          : info.frame_count;

  capture::Frame frame;
  Require(source.Read(&frame), "video '" + info.path + "' has no frame");
  ++stats.frames;

  // First frame: given points or detection.
  landmarks::Shape first;
  if (first_shape_in_image) {
    first = *first_shape_in_image;
  } else {
    Require(static_cast<bool>(redetect), "no initial points and no face detector");
    const auto t0 = Clock::now();
    const auto found = redetect(capture::Pixels(frame), std::nullopt);
    stats.redetect_ms += MsSince(t0);
    ++stats.redetections;
    Require(found.has_value(), "no face found in the first frame of '" + info.path +
                                   "'; give the first frame's points with --init FILE");
    first = *found;
  }
  BlockTrackerOptions tracker_options = options.tracker;
  // Detected first points follow the refitter's own convention: no offset to keep
  // (RefitBiasOptions, block_tracker.h); re-anchoring then moves points onto the fit as before.
  if (!first_shape_in_image) tracker_options.refit_bias.enabled = false;
  // Given skin points keep the blocks where they look as given (GivenPoints::kSkin); given
  // features learn the fit's offset from them once and are then corrected as detected ones.
  const bool given_skin = first_shape_in_image && options.given_points == GivenPoints::kSkin;
  if (!given_skin) tracker_options.refit_bias.follow_rate = 0;
  BlockTracker tracker(tracker_options);
  tracker.Start(capture::Pixels(frame), first);  // validates the points against the frame
  PointFusionOptions fusion_options = options.fusion;
  if (given_skin) fusion_options.dead_zone_iod = options.given_points_dead_zone_iod;
  PointFusion fusion(fusion_options);
  fusion.Reset(first);
  const auto crossings = [&](const landmarks::Shape& s) {
    return landmarks::FindContourCrossings(s, options.contour_tolerance_iod);
  };
  int since_fit = 0;  // frames tracked since the last fit
  // With given skin points the hold is off: the fit's offset that follows its disagreement with
  // the blocks (RefitBiasOptions::follow_rate) chases the step each new box makes (the annotated
  // slice from given points 1.403 % without, 1.510 / 1.572 % with a hold of 0.02 / 0.03 IOD).
  FitBox fit_box(given_skin ? 0.0 : options.fit_box_hold_iod);
  // The second thread for the periodic fit (options.threads = 2), made when there is a refitter.
  std::unique_ptr<TwoLanes> lanes;
  if (refit && options.refit_every > 0 && options.threads == 2) lanes = std::make_unique<TwoLanes>();
  double mean_confidence = 1.0;  // running mean of the frames' match confidence

  std::optional<capture::SkinModel> skin;
  std::optional<cv::Rect> face_box;
  if (options.segment_every > 0) {
    Require(!frame.bgr.empty(), "video '" + info.path +
                                    "': colour segmentation (segment_every) needs BGR frames, the "
                                    "source delivers grey");
    try {
      skin = capture::SkinModel::LearnFromPolygon(frame.bgr, FacePolygon(first));
      stats.segmentation_used = true;
      face_box = BoxOf(first, frame.bgr.size());
    } catch (const Error&) {
      // Too few usable skin pixels (e.g. a grey or very dark face): track without segmentation;
      // the matching scores alone then decide when the face is lost.
      skin.reset();
    }
  }

  TrackStep first_step;
  first_step.success = true;
  first_step.shape_in_image = first;
  first_step.point_confidence.fill(1.0);
  first_step.confidence = 1.0;
  if (!crossings(first).empty()) {
    // Given or detected points that no face has: tracked from, but not written as good.
    ++stats.crossing_frames;
    ++stats.crossing_marked;
    first_step.success = false;
    first_step.confidence = 0.0;
  }
  // Each frame's record goes to the observer while the next frame is tracked: with two lanes, on
  // the blocks' lane after its matching, where it would otherwise wait for the fit's lane (issue
  // 7). In frame order; the frame is moved in, so a source that reuses its buffers cannot
  // overwrite it first; the last record is flushed after the loop.
  struct Pending {
    capture::Frame frame;
    landmarks::FrameRecord record;
    int64_t frames_done = 0;
    bool set = false;
  } pending;
  const auto flush = [&] {
    if (!pending.set) return;
    pending.set = false;
    observer(pending.frame, pending.record);
    ReportProgress(progress, pending.frames_done, total);
  };
  const auto defer = [&](capture::Frame&& f, landmarks::FrameRecord&& record) {
    flush();
    pending.record = std::move(record);
    pending.frame = std::move(f);
    pending.frames_done = stats.frames;
    pending.set = true;
  };
  if (first_step.success) {
    ++stats.tracked;
  } else {
    ++stats.lost;
  }
  defer(std::move(frame), RecordOf(frame, first_step));

  int64_t lost_for = 0;  // consecutive lost frames
  while ((options.max_frames < 0 || stats.frames < options.max_frames) && source.Read(&frame)) {
    ++stats.frames;
    // Colour (BGR) or, from a source asked for grey only, 8-bit luma: the blocks and the fit use
    // intensity alone.
    const cv::Mat& image = capture::Pixels(frame);
    Require(!image.empty() && (image.type() == CV_8UC3 || image.type() == CV_8UC1),
            "video '" + info.path + "': frame " + std::to_string(frame.index) +
                " is not 8-bit BGR or grey");
    TrackStep step;
    bool marked = false;  // tracked, but the shape failed the contour check: written as failed
    if (!tracker.lost()) {
      // The periodic fit of this frame is started speculatively from the previous frame's fused
      // points carried along by the head's motion (the inner eye corners, matched first by the
      // tracker), so it does not wait for the other points: with options.threads = 2 it runs on
      // the second core while they are matched (issue 7). It is kept only when it started from
      // nearly the face box the blocks' points give (options.fit_box_tolerance_iod; both boxes
      // held as options.fit_box_hold_iod says); otherwise (fast motion) the fit is
      // redone from the blocks' points, after them. A fit from the predicted box alone cost
      // accuracy on the real clips (lp_d14 frame 383: 10.4 % from dlib per frame).
      const bool periodic_fit =
          refit && options.refit_every > 0 && since_fit + 1 >= options.refit_every;
      std::optional<landmarks::Shape> early_fit;
      // Set on the fit's lane when the early fit runs: the predicted points' own box, and the
      // (held) box the fit started from.
      std::optional<cv::Rect> predicted_box, early_box;
      landmarks::Shape fit_from;
      std::atomic<int> fit_from_state{0};  // 0: not yet, 1: fit_from is set, 2: never (threw)
      const auto on_stabilised = [&](const landmarks::Shape& predicted) {
        fit_from = predicted;
        fit_from_state.store(1, std::memory_order_release);
        fit_from_state.notify_one();
      };
      const auto track_now = [&] {
        const auto t0 = Clock::now();
        try {
          step = periodic_fit ? tracker.Track(image, on_stabilised) : tracker.Track(image);
        } catch (...) {
          fit_from_state.store(2, std::memory_order_release);
          fit_from_state.notify_one();
          throw;
        }
        stats.track_ms += MsSince(t0);
      };
      const auto early_fit_now = [&] {
        int state = fit_from_state.load(std::memory_order_acquire);
        while (state == 0) {
          fit_from_state.wait(0, std::memory_order_acquire);
          state = fit_from_state.load(std::memory_order_acquire);
        }
        if (state != 1) return;
        const auto t1 = Clock::now();
        predicted_box = FitBox::Of(fit_from);
        early_box = fit_box.Hold(predicted_box, fit_from.InterOcularDistance());
        if (early_box) early_fit = refit(image, *early_box);
        stats.refit_ms += MsSince(t1);
      };
      if (periodic_fit && lanes) {
        // The fit's lane, its fit done, matches points the blocks' lane has not reached.
        lanes->Run([&](int lane) {
          if (lane == 0) {
            track_now();
            flush();  // the last frame's record, while the fit's lane finishes
          } else {
            early_fit_now();
            tracker.HelpMatch();
          }
        });
      } else {
        track_now();
        if (periodic_fit) early_fit_now();
      }
      if (step.success && skin && (stats.frames - 1) % options.segment_every == 0) {
        const auto t1 = Clock::now();
        const capture::FaceMask mask = capture::SegmentFace(frame.bgr, *skin, {}, face_box);
        stats.segment_ms += MsSince(t1);
        const bool on_face =
            mask.face_present &&
            (InsideMask(mask.mask, step.shape_in_image[landmarks::kInnerEyeCornerLeft]) ||
             InsideMask(mask.mask, step.shape_in_image[landmarks::kInnerEyeCornerRight]));
        if (on_face) {
          face_box = mask.box;
        } else {
          ++stats.segment_lost;
          step = TrackStep{};
          step.success = false;
          tracker.MarkLost();  // wait for a re-detection
        }
      }
      if (step.success) {
        fusion.Predict(step.shape_in_image, step.point_confidence);
        ++since_fit;
        // A sudden drop of the match quality (a blink, a fast turn) is when blocks slide: fit now.
        const bool slipping = step.confidence < mean_confidence - options.refit_confidence_drop;
        mean_confidence += 0.1 * (step.confidence - mean_confidence);
        if (slipping) ++stats.refits_on_drop;
        const landmarks::Shape tracked = step.shape_in_image;  // the blocks' result alone
        std::optional<landmarks::Shape> target;  // this frame's fit, in the track's convention
        const auto use_fit = [&](const std::optional<landmarks::Shape>& fit) {
          ++stats.refits;
          since_fit = 0;
          if (fit && fit->AllFinite()) target = tracker.FitTarget(*fit);
        };
        const auto fit_in = [&](const std::optional<cv::Rect>& box) {
          const auto t1 = Clock::now();
          use_fit(box ? refit(image, *box) : std::nullopt);
          fit_box.Use(box);
          stats.refit_ms += MsSince(t1);
        };
        const std::optional<cv::Rect> blocks_box = FitBox::Of(step.shape_in_image);
        const double iod_px = step.shape_in_image.InterOcularDistance();
        // An extra fit (a confidence drop between periodic fits, a contour repair) starts from
        // this frame's blocks: it is asked for because of them.
        const auto fit_now = [&] { fit_in(fit_box.Hold(blocks_box, iod_px)); };
        if (periodic_fit) {
          // Kept when the points it started from gave nearly the blocks' box (their own boxes:
          // the hold decides the box a fit starts from, not whether the start was right).
          if (early_box && blocks_box &&
              EdgesWithin(*predicted_box, *blocks_box, options.fit_box_tolerance_iod * iod_px)) {
            use_fit(early_fit);
            fit_box.Use(early_box);
          } else {
            const std::optional<cv::Rect> box = fit_box.Hold(blocks_box, iod_px, early_box);
            if (box && early_box && *box == *early_box) {
              use_fit(early_fit);  // the redo would start from the early fit's own box
              fit_box.Use(box);
            } else {
              ++stats.refits_redone;
              fit_in(box);
            }
          }
        } else if (refit && options.refit_every > 0 && slipping) {
          fit_now();
        }
        if (target) {
          if (given_skin) {
            // Given skin points: the dead zone only where the point still looks as it did when
            // it was given (TrackVideoOptions::given_points_dead_zone_iod), and a fit's point
            // that looks less like the point's first frame than the blocks' is left out
            // (TrackVideoOptions::skin_fit_ncc_margin).
            std::array<double, landmarks::kNumPoints> dead_zone{};
            for (size_t k = 0; k < dead_zone.size(); ++k) {
              dead_zone[k] = tracker.last_first_ncc()[k] >= tracker_options.refit_bias.follow_min_ncc
                                 ? options.given_points_dead_zone_iod
                                 : 0.0;
            }
            landmarks::Shape fit = *target;
            if (options.skin_fit_ncc_margin >= 0) {
              const auto at_fit = tracker.FirstTemplateNcc(image, fit);
              const auto at_blocks = tracker.FirstTemplateNcc(image, tracked);
              for (int i = 0; i < landmarks::kNumPoints; ++i) {
                const size_t k = static_cast<size_t>(i);
                if (at_blocks[k] > at_fit[k] + options.skin_fit_ncc_margin) {
                  fit[i] = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
                }
              }
            }
            fusion.Update(fit, &dead_zone);
          } else {
            fusion.Update(*target);
          }
          tracker.SetShape(image, fusion.shape());
          step.shape_in_image = tracker.last_shape_in_image();
        }
        // Contour check: a part folded over itself or across another (a block slid onto the
        // wrong edge, or a fit gone wrong) is repaired by the first sound one of the fit alone
        // and the blocks alone; when neither is sound the frame is marked failed. The tracker
        // goes on from the repaired (or its own) points.
        if (!crossings(step.shape_in_image).empty()) {
          ++stats.crossing_frames;
          if (!target && refit) fit_now();
          std::optional<landmarks::Shape> sound;
          if (target && crossings(*target).empty()) {
            sound = *target;
          } else if (crossings(tracked).empty()) {
            sound = tracked;
          }
          if (sound) {
            ++stats.crossing_repaired;
            fusion.Reset(*sound);
            tracker.SetShape(image, *sound);
            step.shape_in_image = tracker.last_shape_in_image();
          } else {
            ++stats.crossing_marked;
            marked = true;
          }
        }
      }
      if (!step.success) lost_for = 0;
    }
    if (!step.success && !marked) {
      // Lost (this frame or before): re-detect every few frames.
      const bool try_now = redetect && (lost_for % options.redetect_every == 0);
      ++lost_for;
      if (try_now) {
        const auto t0 = Clock::now();
        const auto found = redetect(image, tracker.last_shape_in_image());
        stats.redetect_ms += MsSince(t0);
        ++stats.redetections;
        if (found && found->AllFinite()) {
          step = tracker.Reacquire(image, *found);
          fusion.Reset(step.shape_in_image);
          fit_box.Use(std::nullopt);  // a new start: no box to hold
          since_fit = 0;
          ++stats.reacquisitions;
          lost_for = 0;
          if (!crossings(step.shape_in_image).empty()) {
            ++stats.crossing_frames;
            ++stats.crossing_marked;
            marked = true;
          }
        }
      }
    }
    if (marked) {
      // The tracker goes on from its points, but they are not written as a good shape.
      step.success = false;
      step.confidence = 0.0;
    }
    if (step.success) {
      ++stats.tracked;
    } else {
      ++stats.lost;
    }
    defer(std::move(frame), RecordOf(frame, step));
  }
  flush();
  return stats;
}

}  // namespace expcap::tracking
