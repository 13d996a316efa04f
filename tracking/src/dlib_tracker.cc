#include "expcap/tracking/dlib_tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "expcap/base/error.h"
#include "expcap/capture/skin_segmentation.h"
#include "expcap/landmarks/shape_checks.h"

namespace expcap::tracking {
namespace {

namespace lm = expcap::landmarks;

double IoU(const cv::Rect& a, const cv::Rect& b) {
  const double inter = (a & b).area();
  const double uni = static_cast<double>(a.area()) + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

// The middle 60% of a face box: cheeks, nose and mouth, no hair or background.
cv::Rect CentralPart(const cv::Rect& box) {
  return cv::Rect(box.x + box.width / 5, box.y + box.height / 5, std::max(1, box.width * 3 / 5),
                  std::max(1, box.height * 3 / 5));
}

double Ms(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

}  // namespace

void DlibTrackOptions::Check() const {
  Require(redetect_every >= 0, "dlib tracking: redetect_every must be >= 0, got " +
                                   std::to_string(redetect_every));
  Require(min_box_iou >= 0.0 && min_box_iou < 1.0,
          "dlib tracking: min_box_iou must be in [0, 1), got " + std::to_string(min_box_iou));
  Require(max_scale_change > 0.0 && std::isfinite(max_scale_change),
          "dlib tracking: max_scale_change must be > 0, got " + std::to_string(max_scale_change));
  Require(contour_tolerance_iod >= 0.0 && contour_tolerance_iod < 0.5,
          "dlib tracking: contour_tolerance_iod must be in [0, 0.5), got " +
              std::to_string(contour_tolerance_iod));
  Require(min_skin_fraction >= 0.0 && min_skin_fraction <= 1.0,
          "dlib tracking: min_skin_fraction must be in [0, 1], got " + std::to_string(min_skin_fraction));
  Require(max_frames == -1 || max_frames > 0,
          "dlib tracking: max_frames must be -1 (all) or > 0, got " + std::to_string(max_frames));
}

landmarks::ShapeSequence DlibTrackVideo(capture::FrameSource& source, FaceLandmarkDetector& detector,
                                        const DlibTrackOptions& options, ProgressFn progress,
                                        DlibTrackStats* stats) {
  options.Check();
  using Clock = std::chrono::steady_clock;
  DlibTrackStats local;
  lm::ShapeSequence seq;
  const capture::SourceInfo& info = source.info();
  seq.meta.source = info.path;
  seq.meta.fps = info.fps;
  seq.meta.width = info.width;
  seq.meta.height = info.height;
  seq.meta.generator = "expcap dlib";
  seq.meta.settings_json = "{\"tracker\":\"dlib\",\"redetect_every\":" + std::to_string(options.redetect_every) +
                           ",\"min_box_iou\":" + std::to_string(options.min_box_iou) +
                           ",\"max_scale_change\":" + std::to_string(options.max_scale_change) +
 ",\"verify_skin\":" + std::string(options.verify_skin ? "true" : "false") +
                           ",\"min_skin_fraction\":" + std::to_string(options.min_skin_fraction) +
                           ",\"detect_max_side\":" + std::to_string(detector.options().detect_max_side) +
                           ",\"upsample\":" + std::to_string(detector.options().upsample) + "}";
  int64_t total = info.frame_count;
  if (options.max_frames > 0) total = total > 0 ? std::min(total, options.max_frames) : options.max_frames;

  std::optional<lm::Shape> previous;  // last successful shape, image pixels
  std::optional<capture::SkinModel> skin;  // learned at the last detection
  capture::Frame frame;
  int64_t since_detection = 0;
  while ((options.max_frames < 0 || local.frames < options.max_frames) && source.Read(&frame)) {
    ++local.frames;
    lm::FrameRecord rec;
    rec.frame_index = frame.index;
    rec.timestamp_s = frame.timestamp_s;

    std::optional<Detection> found;
    // Every redetect_every-th frame (1: every frame) runs the detector.
    const bool periodic = options.redetect_every > 0 && since_detection + 1 >= options.redetect_every;
    if (previous && !periodic) {
      // The refit box comes from the previous points through the average box-to-points relation
      // of dlib's detector. (Keeping the relation of the last detection instead lets a refit
      // chain drift off a generated face within ~25 frames: the predictor's answer moves with
      // a biased box, and the bias feeds back.)
      const cv::Rect prev_box = DlibBoxFromShape(*previous);
      const auto t0 = Clock::now();
      Detection refit = detector.Refit(frame.bgr, prev_box);
      local.refit_ms += Ms(Clock::now() - t0);
      ++local.refits;
      // Lost when the refit points jumped or changed size: the predictor always returns a shape,
      // even on background, so plausibility against the previous frame is the test.
      bool ok = refit.shape_in_image.AllFinite();
      if (ok) {
        const cv::Rect new_box = DlibBoxFromShape(refit.shape_in_image);
        const double ratio = refit.shape_in_image.InterOcularDistance() / previous->InterOcularDistance();
        ok = IoU(new_box, prev_box) >= options.min_box_iou && std::abs(ratio - 1.0) <= options.max_scale_change;
        if (ok && skin && frame.bgr.type() == CV_8UC3) {
          ok = capture::SkinFractionInBox(frame.bgr, *skin, CentralPart(new_box)) >= options.min_skin_fraction;
        }
      }
      if (ok) found = std::move(refit);
    }
    if (!found) {
      const auto t0 = Clock::now();
      std::vector<Detection> dets = detector.Detect(frame.bgr);
      local.detect_ms += Ms(Clock::now() - t0);
      ++local.detections;
      since_detection = 0;
      if (!dets.empty()) {
        // Keep the same face: the one overlapping the previous face most when there was one,
        // else (or when none overlaps) the largest.
        auto pick = std::max_element(dets.begin(), dets.end(), [](const Detection& a, const Detection& b) {
          return a.box.area() < b.box.area();
        });
        if (previous) {
          const cv::Rect prev_box = DlibBoxFromShape(*previous);
          const auto nearest = std::max_element(dets.begin(), dets.end(), [&](const Detection& a, const Detection& b) {
            return IoU(a.box, prev_box) < IoU(b.box, prev_box);
          });
          if (IoU(nearest->box, prev_box) > 0.0) pick = nearest;
        }
        if (pick->shape_in_image.AllFinite()) {
          skin.reset();
          if (options.verify_skin && frame.bgr.type() == CV_8UC3) {
            try {
              skin = capture::SkinModel::Learn(frame.bgr, pick->box & cv::Rect(0, 0, frame.bgr.cols, frame.bgr.rows));
            } catch (const Error&) {
              // Too few usable pixels (very dark face): track without the colour check.
            }
          }
          found = std::move(*pick);
        }
      }
    } else {
      ++since_detection;
    }

    if (found) {
      rec.success = true;
      rec.confidence = 1.0;
      // dlib's shape_predictor returns whole pixels; the baseline is dlib as it ships, so the
      // cascade's sub-pixel points (shape_cascade.h) are rounded the same way here.
      rec.shape = found->shape_in_image;
      for (Eigen::Vector2d& p : rec.shape.points) p = (p.array() + 0.5).floor().matrix();
      previous = rec.shape;
      ++local.face_found;
      if (!lm::FindContourCrossings(rec.shape, options.contour_tolerance_iod).empty()) {
        ++local.crossing_frames;
      }
    } else {
      rec.success = false;
      rec.confidence = 0.0;
      previous.reset();
    }
    seq.frames.push_back(std::move(rec));
    ReportProgress(progress, local.frames, total);
  }
  if (stats) *stats = local;
  return seq;
}

}  // namespace expcap::tracking
