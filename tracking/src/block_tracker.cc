#include "expcap/tracking/block_tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include "expcap/base/data_path.h"
#include "expcap/base/error.h"

namespace expcap::tracking {
namespace {

using landmarks::Affine2d;
using landmarks::kNumPoints;

constexpr std::array<int, 2> kReference = {landmarks::kInnerEyeCornerLeft,
                                           landmarks::kInnerEyeCornerRight};

bool IsReference(int i) { return i == kReference[0] || i == kReference[1]; }

Eigen::Vector2i RoundVec(const Eigen::Vector2d& v) {
  return {static_cast<int>(std::lround(v.x())), static_cast<int>(std::lround(v.y()))};
}

// Part of each point, computed once from the scheme.
const std::array<landmarks::Part, kNumPoints>& PartOfPoint() {
  static const std::array<landmarks::Part, kNumPoints> table = [] {
    std::array<landmarks::Part, kNumPoints> t{};
    for (const auto& info : landmarks::Points()) t[static_cast<size_t>(info.index)] = info.part;
    return t;
  }();
  return table;
}

// The face outline in the first frame (image px): the jaw contour, closed by a line 0.35 IOD
// above the brows (forehead), so that contour blocks can be masked to face pixels.
std::vector<cv::Point2f> FaceOutline(const landmarks::Shape& s) {
  const Eigen::Vector2d eye = s[landmarks::kOuterEyeCornerRight] - s[landmarks::kOuterEyeCornerLeft];
  const double iod = eye.norm();
  const Eigen::Vector2d up = Eigen::Vector2d(eye.y(), -eye.x()) / std::max(iod, 1e-9);
  std::vector<cv::Point2f> poly;
  for (int i : landmarks::PartPoints(landmarks::Part::kJaw)) {
    poly.emplace_back(static_cast<float>(s[i].x()), static_cast<float>(s[i].y()));
  }
  for (landmarks::Part part : {landmarks::Part::kBrowRight, landmarks::Part::kBrowLeft}) {
    const auto idx = landmarks::PartPoints(part);
    for (auto it = idx.rbegin(); it != idx.rend(); ++it) {
      const Eigen::Vector2d p = s[*it] + 0.35 * iod * up;
      poly.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    }
  }
  return poly;
}

// Template weights: 1 for samples inside the face outline (or within 1.5 px of it), else 0.
// Falls back to all ones when too little of the block is face (weights then would not decide).
std::vector<float> FaceWeights(const std::vector<cv::Point2f>& outline, const Eigen::Vector2d& centre,
                               int size, double step) {
  std::vector<float> w(static_cast<size_t>(size * size), 1.f);
  const double h = step * (size - 1) / 2.0;
  int inside = 0;
  for (int v = 0; v < size; ++v) {
    for (int u = 0; u < size; ++u) {
      const cv::Point2f q(static_cast<float>(centre.x() - h + step * u),
                          static_cast<float>(centre.y() - h + step * v));
      const bool in = cv::pointPolygonTest(outline, q, true) >= -1.5;
      w[static_cast<size_t>(v * size + u)] = in ? 1.f : 0.f;
      inside += in ? 1 : 0;
    }
  }
  if (inside == size * size || inside < size * size * 3 / 10) return {};
  return w;
}

}  // namespace

void BlockTrackerOptions::Check() const {
  match.Check();
  Require(reference_search >= 1 && reference_search <= 64,
          "reference search range must be in [1, 64] pixels, got " +
              std::to_string(reference_search));
  Require(anchor_radius >= 0 && anchor_radius <= match.search,
          "anchor radius must be in [0, search], got " + std::to_string(anchor_radius));
  Require(anchor_min_ncc >= -1 && anchor_min_ncc <= 1.0,
          "anchor_min_ncc must be in [-1, 1], got " + std::to_string(anchor_min_ncc));
  Require(min_point_ncc >= -1 && min_point_ncc <= 1.0,
          "min_point_ncc must be in [-1, 1], got " + std::to_string(min_point_ncc));
  Require(lost_mean_ncc >= -1 && lost_mean_ncc <= 1.0,
          "lost_mean_ncc must be in [-1, 1], got " + std::to_string(lost_mean_ncc));
  Require(lost_first_ncc >= -1 && lost_first_ncc <= 1.0,
          "lost_first_ncc must be in [-1, 1], got " + std::to_string(lost_first_ncc));
  Require(lost_reference_ncc >= -1 && lost_reference_ncc <= 1.0,
          "lost_reference_ncc must be in [-1, 1], got " + std::to_string(lost_reference_ncc));
  Require(part_tolerance > 0 && loose_part_tolerance > 0,
          "part tolerances must be > 0, got " + std::to_string(part_tolerance) + " and " +
              std::to_string(loose_part_tolerance));
  Require(shape_tolerance_iod >= 0 && shape_tolerance_iod < 1.0,
          "shape_tolerance_iod must be in [0, 1) IOD, got " + std::to_string(shape_tolerance_iod));
  Require(max_outside > 0 && max_outside <= 1.0,
          "max_outside must be in (0, 1], got " + std::to_string(max_outside));
  Require(max_scale_change > 0, "max_scale_change must be > 0, got " +
                                    std::to_string(max_scale_change));
  Require(max_frame_scale_change > 0, "max_frame_scale_change must be > 0, got " +
                                          std::to_string(max_frame_scale_change));
  Require(std::isfinite(max_frame_stab_scale_step) && max_frame_stab_scale_step >= 0,
          "max_frame_stab_scale_step must be >= 0, got " + std::to_string(max_frame_stab_scale_step));
  Require(refit_bias.average_refits >= 1 && refit_bias.average_refits <= 1000,
          "refit_bias.average_refits must be in [1, 1000], got " +
              std::to_string(refit_bias.average_refits));
  Require(refit_bias.dead_zone_iod >= 0 && refit_bias.dead_zone_iod < 1.0,
          "refit_bias.dead_zone_iod must be in [0, 1) IOD, got " +
              std::to_string(refit_bias.dead_zone_iod));
  Require(refit_bias.follow_rate >= 0 && refit_bias.follow_rate <= 1.0,
          "refit_bias.follow_rate must be in [0, 1], got " + std::to_string(refit_bias.follow_rate));
  Require(refit_bias.follow_min_ncc >= -1 && refit_bias.follow_min_ncc <= 1.0,
          "refit_bias.follow_min_ncc must be in [-1, 1], got " +
              std::to_string(refit_bias.follow_min_ncc));
}

Affine2d SimilarityFromTwoPoints(const Eigen::Vector2d& a_now, const Eigen::Vector2d& b_now,
                                 const Eigen::Vector2d& a_ref, const Eigen::Vector2d& b_ref,
                                 bool with_scale) {
  const Eigen::Vector2d v_now = b_now - a_now, v_ref = b_ref - a_ref;
  const double angle = std::atan2(v_ref.y(), v_ref.x()) - std::atan2(v_now.y(), v_now.x());
  const double scale = with_scale && v_now.norm() > 1e-9 ? v_ref.norm() / v_now.norm() : 1.0;
  Eigen::Matrix2d r;
  r << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
  r *= scale;
  const Eigen::Vector2d m_now = 0.5 * (a_now + b_now), m_ref = 0.5 * (a_ref + b_ref);
  Affine2d t;
  t.leftCols<2>() = r;
  t.col(2) = m_ref - r * m_now;
  return t;
}

BlockTracker::BlockTracker(const BlockTrackerOptions& options) : options_(options) {
  options_.Check();
}

cv::Mat BlockTracker::ToGray(const cv::Mat& frame, bool face_region_only) {
  Require(!frame.empty(), "tracker: empty frame");
  gray_valid_ = cv::Rect(0, 0, frame.cols, frame.rows);  // the whole frame, but for a face region
  if (frame.type() == CV_8UC1) return frame;
  Require(frame.type() == CV_8UC3, "tracker: frames must be 8-bit BGR or gray");
  if (!face_region_only || gray_.size() != frame.size() || !last_shape_.AllFinite()) {
    cv::cvtColor(frame, gray_, cv::COLOR_BGR2GRAY);
    return gray_;
  }
  // Only the pixels any block or window can reach this frame: the last shape's box grown by the
  // largest window (in stabilised pixels, times the stabilising scale) and the reference search.
  // Converting a face region instead of a 720p frame saves most of the grey conversion.
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const auto& p : last_shape_.points) {
    x0 = std::min(x0, p.x());
    y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x());
    y1 = std::max(y1, p.y());
  }
  const double scale = std::sqrt(std::abs(image_from_stab_.leftCols<2>().determinant()));
  const double margin =
      2.0 * (std::max(scale, 1.0) * (options_.match.window() + 2) + options_.reference_search) + 4;
  const cv::Rect roi =
      cv::Rect(cv::Point(static_cast<int>(x0 - margin), static_cast<int>(y0 - margin)),
               cv::Point(static_cast<int>(x1 + margin) + 1, static_cast<int>(y1 + margin) + 1)) &
      cv::Rect(0, 0, frame.cols, frame.rows);
  if (roi.area() > 0) {
    cv::Mat dst = gray_(roi);
    cv::cvtColor(frame(roi), dst, cv::COLOR_BGR2GRAY);
  }
  gray_valid_ = roi;
  return gray_;
}

void BlockTracker::Start(const cv::Mat& frame, const landmarks::Shape& shape_in_image) {
  const cv::Mat gray = ToGray(frame, false).clone();
  size_ = gray.size();
  for (int i = 0; i < kNumPoints; ++i) {
    const Eigen::Vector2d& p = shape_in_image[i];
    Require(std::isfinite(p.x()) && std::isfinite(p.y()),
            "initial points: point " + std::to_string(i) + " (" +
                std::string(landmarks::Point(i).name) + ") is not a finite number");
    Require(p.x() >= 0 && p.y() >= 0 && p.x() <= size_.width - 1 && p.y() <= size_.height - 1,
            "initial points: point " + std::to_string(i) + " (" +
                std::string(landmarks::Point(i).name) + ") at (" + std::to_string(p.x()) + ", " +
                std::to_string(p.y()) + ") is outside the " + std::to_string(size_.width) + "x" +
                std::to_string(size_.height) + " frame");
  }
  first_reference_distance_ = (shape_in_image[kReference[0]] - shape_in_image[kReference[1]]).norm();
  Require(first_reference_distance_ > 2.0,
          "initial points: the inner eye corners (points 38 and 41) are " +
              std::to_string(first_reference_distance_) + " px apart; they must be distinct");
  first_shape_ = shape_in_image;
  last_shape_ = shape_in_image;
  templates_deferred_ = false;
  image_from_stab_ = landmarks::IdentityAffine();
  points_.assign(kNumPoints, PointState{});
  const BlockMatchOptions& m = options_.match;
  const bool pyramid = m.strategy == SearchStrategy::kPyramid;
  const std::vector<cv::Point2f> outline = FaceOutline(shape_in_image);
  for (int i = 0; i < kNumPoints; ++i) {
    PointState& p = points_[static_cast<size_t>(i)];
    p.in_stab = shape_in_image[i];
    SamplePatch(gray, PatchToImage(image_from_stab_, p.in_stab, m.block), m.block, &p.first);
    if (options_.mask_background) p.first.weight = FaceWeights(outline, p.in_stab, m.block, 1.0);
    p.first_terms.Compute(p.first);
    if (pyramid) {
      SamplePatch(gray, PatchToImage(image_from_stab_, p.in_stab, HalfBlock(m), 2.0), HalfBlock(m),
                  &p.first_half);
      if (options_.mask_background) {
        p.first_half.weight = FaceWeights(outline, p.in_stab, HalfBlock(m), 2.0);
      }
    }
    p.prev = p.first;
    p.prev_half = p.first_half;
  }
  for (size_t j = 0; j < 2; ++j) {
    reference_in_image_[j] = shape_in_image[kReference[j]];
    reference_velocity_[j].setZero();
  }
  last_confidence_.fill(1.0);
  bias_samples_ = 0;
  fit_bias_in_stab_.fill(Eigen::Vector2d::Zero());
  started_ = true;
  lost_ = false;
}

BlockTracker::PointMatch BlockTracker::MatchPoint(const cv::Mat& gray, PointState& p,
                                                  const Affine2d& image_from_frame,
                                                  const Eigen::Vector2d& centre_in_frame,
                                                  int search) {
  BlockMatchOptions m = options_.match;
  m.search = search;
  // The window is sampled as the searches read it (about half of it: LazyWindow).
  thread_local LazyWindow window;
  thread_local Patch window_half;
  PointMatch out;
  out.outside = window.Reset(gray, PatchToImage(image_from_frame, centre_in_frame, m.window()),
                             m.window());
  const bool pyramid = m.strategy == SearchStrategy::kPyramid;
  if (pyramid) {
    SamplePatch(gray, PatchToImage(image_from_frame, centre_in_frame, HalfWindow(m), 2.0),
                HalfWindow(m), &window_half);
  }
  const Eigen::Vector2i start = RoundVec(p.velocity);
  // Integer searches with both templates; only the winner is refined to sub-pixel.
  BlockMatchOptions integer = m;
  integer.subpixel = Subpixel::kNone;
  const MatchResult by_prev = MatchBlock(p.prev, window, integer, start,
                                         pyramid ? &p.prev_half : nullptr,
                                         pyramid ? &window_half : nullptr);
  const MatchResult by_first =
      MatchBlockNear(p.first, window, integer, RoundVec(by_prev.offset), options_.anchor_radius,
                     &p.first_terms);
  const bool anchored = by_first.ncc >= options_.anchor_min_ncc;
  const MatchResult& chosen = anchored ? by_first : by_prev;
  out.position = centre_in_frame + RefineOffset(anchored ? p.first : p.prev, window, m,
                                                RoundVec(chosen.offset), anchored ? &p.first_terms : nullptr);
  out.ncc = chosen.ncc;
  out.anchored = anchored;
  out.first_ncc = by_first.ncc;
  out.evaluations = by_prev.evaluations + by_first.evaluations;
  return out;
}

bool BlockTracker::MatchNextPoint() {
  SharedMatch& s = *shared_;
  const int i = s.next.fetch_add(1, std::memory_order_acq_rel);
  if (i >= kNumPoints) return false;
  if (!IsReference(i)) {
    try {
      PointState& p = points_[static_cast<size_t>(i)];
      SamplePending(p);
      s.results[static_cast<size_t>(i)] =
          MatchPoint(*s.gray, p, *s.image_from_stab, p.in_stab, options_.match.search);
    } catch (...) {
      // Track rethrows the first once every point is done.
      if (!s.failed.exchange(true, std::memory_order_acq_rel)) s.error = std::current_exception();
    }
  }
  s.done.fetch_add(1, std::memory_order_acq_rel);
  return true;
}

int BlockTracker::HelpMatch() {
  if (!shared_->open.load(std::memory_order_acquire)) return 0;
  int matched = 0;
  while (MatchNextPoint()) ++matched;
  return matched;
}

void BlockTracker::UpdateTemplates(const cv::Mat& gray, const Affine2d& image_from_stab) {
  const BlockMatchOptions& m = options_.match;
  const bool pyramid = m.strategy == SearchStrategy::kPyramid;
  templates_deferred_ = false;
  for (PointState& p : points_) {
    p.prev_pending = false;
    SamplePatch(gray, PatchToImage(image_from_stab, p.in_stab, m.block), m.block, &p.prev);
    if (pyramid) {
      SamplePatch(gray, PatchToImage(image_from_stab, p.in_stab, HalfBlock(m), 2.0), HalfBlock(m),
                  &p.prev_half);
    }
  }
}

namespace {

// Whether every sample SamplePatch takes through `image_from_patch` (size x size) and its 2x2
// neighbourhood lies inside `roi` (and the image: SamplePatch's no-clamping case).
bool PatchInside(const Affine2d& image_from_patch, int size, const cv::Rect& roi) {
  const double s1 = size - 1;
  for (const auto& [u, v] : {std::pair{0.0, 0.0}, {s1, 0.0}, {0.0, s1}, {s1, s1}}) {
    const double x = image_from_patch(0, 0) * u + image_from_patch(0, 1) * v + image_from_patch(0, 2);
    const double y = image_from_patch(1, 0) * u + image_from_patch(1, 1) * v + image_from_patch(1, 2);
    if (!(x >= roi.x && y >= roi.y && x + 2 < roi.x + roi.width && y + 2 < roi.y + roi.height)) {
      return false;
    }
  }
  return true;
}

}  // namespace

bool BlockTracker::DeferTemplate(PointState& p) {
  const BlockMatchOptions& m = options_.match;
  if (!templates_deferred_ ||
      !PatchInside(PatchToImage(template_map_, p.in_stab, m.block), m.block, template_roi_) ||
      (m.strategy == SearchStrategy::kPyramid &&
       !PatchInside(PatchToImage(template_map_, p.in_stab, HalfBlock(m), 2.0), HalfBlock(m),
                    template_roi_))) {
    return false;
  }
  p.prev_pending = true;
  p.prev_centre = p.in_stab;
  return true;
}

void BlockTracker::DeferTemplates(const cv::Mat& gray) {
  const BlockMatchOptions& m = options_.match;
  // The points' blocks (a half block at step 2 reaches as far) with room for SetShape's moves.
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const PointState& p : points_) {
    const Eigen::Vector2d q = landmarks::Apply(image_from_stab_, p.in_stab);
    x0 = std::min(x0, q.x());
    y0 = std::min(y0, q.y());
    x1 = std::max(x1, q.x());
    y1 = std::max(y1, q.y());
  }
  const double scale = std::sqrt(std::abs(image_from_stab_.leftCols<2>().determinant()));
  const double margin = std::max(scale, 1.0) * 2.0 * (m.block + 2);
  templates_deferred_ = false;
  if (std::isfinite(x0) && std::isfinite(x1) && std::isfinite(y0) && std::isfinite(y1)) {
    template_roi_ =
        cv::Rect(cv::Point(static_cast<int>(std::max(x0 - margin, -1.0)),
                           static_cast<int>(std::max(y0 - margin, -1.0))),
                 cv::Point(static_cast<int>(std::min(x1 + margin, 1e6)) + 1,
                           static_cast<int>(std::min(y1 + margin, 1e6)) + 1)) &
        gray_valid_;  // only pixels this frame's conversion wrote
    if (template_roi_.area() > 0) {
      template_gray_.create(gray.size(), CV_8UC1);
      gray(template_roi_).copyTo(template_gray_(template_roi_));
      template_map_ = image_from_stab_;
      templates_deferred_ = true;
    }
  }
  const bool pyramid = m.strategy == SearchStrategy::kPyramid;
  for (PointState& p : points_) {
    if (DeferTemplate(p)) continue;
    p.prev_pending = false;
    SamplePatch(gray, PatchToImage(image_from_stab_, p.in_stab, m.block), m.block, &p.prev);
    if (pyramid) {
      SamplePatch(gray, PatchToImage(image_from_stab_, p.in_stab, HalfBlock(m), 2.0), HalfBlock(m),
                  &p.prev_half);
    }
  }
}

void BlockTracker::SamplePending(PointState& p) {
  if (!p.prev_pending) return;
  const BlockMatchOptions& m = options_.match;
  SamplePatch(template_gray_, PatchToImage(template_map_, p.prev_centre, m.block), m.block, &p.prev);
  if (m.strategy == SearchStrategy::kPyramid) {
    SamplePatch(template_gray_, PatchToImage(template_map_, p.prev_centre, HalfBlock(m), 2.0),
                HalfBlock(m), &p.prev_half);
  }
  p.prev_pending = false;
}

TrackStep BlockTracker::Track(const cv::Mat& frame) { return Track(frame, {}); }

TrackStep BlockTracker::Track(
    const cv::Mat& frame,
    const std::function<void(const landmarks::Shape& predicted_in_image)>& on_stabilised) {
  if (!started_ || lost_) throw std::logic_error("BlockTracker::Track before Start or when lost");
  const cv::Mat gray = ToGray(frame, true);
  Require(gray.size() == size_, "tracker: frame size changed from " + std::to_string(size_.width) +
                                    "x" + std::to_string(size_.height) + " to " +
                                    std::to_string(gray.cols) + "x" + std::to_string(gray.rows));
  TrackStep step;
  std::array<double, kNumPoints> ncc{};
  std::array<double, kNumPoints> first_ncc{};
  double sum_first_ncc = 0.0;

  // Step 2: the inner eye corners, matched in the previous frame's stabilised frame (so their
  // blocks keep the head's rotation), with the previous image motion as the descent start.
  std::array<Eigen::Vector2d, 2> ref_now;
  double worst_outside = 0.0;
  for (size_t j = 0; j < 2; ++j) {
    PointState& p = points_[static_cast<size_t>(kReference[j])];
    SamplePending(p);
    const Eigen::Vector2d centre = landmarks::Apply(landmarks::Inverse(image_from_stab_),
                                                    reference_in_image_[j]);
    const PointMatch r = MatchPoint(gray, p, image_from_stab_, centre, options_.reference_search);
    ref_now[j] = landmarks::Apply(image_from_stab_, r.position);
    ncc[static_cast<size_t>(kReference[j])] = r.ncc;
    first_ncc[static_cast<size_t>(kReference[j])] = r.first_ncc;
    sum_first_ncc += r.first_ncc;
    worst_outside = std::max(worst_outside, r.outside);
    step.evaluations += r.evaluations;
  }
  Affine2d stab_from_image =
      SimilarityFromTwoPoints(ref_now[0], ref_now[1], first_shape_[kReference[0]],
                              first_shape_[kReference[1]], options_.stabilize_scale);
  if (options_.stabilize_scale && options_.max_frame_stab_scale_step > 0) {
    // The inner eye corners are ~0.35 IOD apart, so a pixel's error in each is a 5-10 % error of
    // the scale they give, and a blink moves them more (annotated slice frame 756: +20 %, which
    // put the chin 0.5 IOD low in the stabilised frame and its block slid there). A face's size
    // changes by far less from one frame to the next: the stabilising scale moves from the last
    // frame's by at most this factor, about the corners' midpoint; the blocks take up the rest.
    const double last = 1.0 / std::sqrt(std::abs(image_from_stab_.leftCols<2>().determinant()));
    const double now = std::sqrt(std::abs(stab_from_image.leftCols<2>().determinant()));
    const double step_max = 1.0 + options_.max_frame_stab_scale_step;
    const double kept = last * std::clamp(now / last, 1.0 / step_max, step_max);
    if (kept != now) {
      const Eigen::Vector2d mid_now = 0.5 * (ref_now[0] + ref_now[1]);
      const Eigen::Vector2d mid_first = 0.5 * (first_shape_[kReference[0]] + first_shape_[kReference[1]]);
      stab_from_image.leftCols<2>() *= kept / now;
      stab_from_image.col(2) = mid_first - stab_from_image.leftCols<2>() * mid_now;
    }
  }
  const Affine2d image_from_stab = landmarks::Inverse(stab_from_image);
  const double scale_now =
      (ref_now[0] - ref_now[1]).norm() / std::max(first_reference_distance_, 1e-9);
  // Step 3's points open for sharing before the fit can start (on_stabilised), so that the lane
  // that fits can join in when its fit is done (HelpMatch).
  SharedMatch& shared = *shared_;
  shared.gray = &gray;
  shared.image_from_stab = &image_from_stab;
  shared.error = nullptr;
  shared.failed.store(false, std::memory_order_relaxed);
  shared.done.store(0, std::memory_order_relaxed);
  shared.next.store(0, std::memory_order_relaxed);
  shared.open.store(true, std::memory_order_release);
  struct CloseShared {
    SharedMatch& s;
    ~CloseShared() {
      // Nothing more to claim, and every claimed point done, before Track's inputs go (also
      // when Track throws before step 3: a helper may have started on it).
      const int claimed = std::min(s.next.exchange(kNumPoints, std::memory_order_acq_rel), kNumPoints);
      while (s.done.load(std::memory_order_acquire) < claimed) std::this_thread::yield();
      s.open.store(false, std::memory_order_release);
    }
  } close_shared{shared};
  if (on_stabilised) {
    // Last frame's points, moved with the head: image <- stabilised (now) <- image (last frame).
    const Affine2d now_from_last = landmarks::Compose(image_from_stab, landmarks::Inverse(image_from_stab_));
    on_stabilised(landmarks::Apply(now_from_last, last_shape_));
  }

  // Step 3: every other point in the stabilised frame.
  std::vector<Eigen::Vector2d> new_in_stab(kNumPoints);
  while (MatchNextPoint()) {
  }
  while (shared.done.load(std::memory_order_acquire) < kNumPoints) std::this_thread::yield();
  if (shared.error) std::rethrow_exception(shared.error);
  for (int i = 0; i < kNumPoints; ++i) {
    if (IsReference(i)) {
      new_in_stab[static_cast<size_t>(i)] =
          landmarks::Apply(stab_from_image, ref_now[i == kReference[0] ? 0 : 1]);
      continue;
    }
    const PointMatch& r = shared.results[static_cast<size_t>(i)];
    new_in_stab[static_cast<size_t>(i)] = r.position;
    ncc[static_cast<size_t>(i)] = r.ncc;
    first_ncc[static_cast<size_t>(i)] = r.first_ncc;
    sum_first_ncc += r.first_ncc;
    step.evaluations += r.evaluations;
  }

  // Part constraint: badly matched points take their part's mean motion of well matched ones.
  const auto& part_of = PartOfPoint();
  for (landmarks::Part part : landmarks::kAllParts) {
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    double weight = 0.0;
    for (int i : landmarks::PartPoints(part)) {
      const size_t k = static_cast<size_t>(i);
      if (ncc[k] >= options_.min_point_ncc && !IsReference(i)) {
        sum += ncc[k] * (new_in_stab[k] - points_[k].in_stab);
        weight += ncc[k];
      }
    }
    const Eigen::Vector2d mean_motion = weight > 0 ? Eigen::Vector2d(sum / weight)
                                                   : Eigen::Vector2d::Zero();
    for (int i : landmarks::PartPoints(part)) {
      const size_t k = static_cast<size_t>(i);
      if (ncc[k] < options_.min_point_ncc && !IsReference(i) && part_of[k] == part) {
        new_in_stab[k] = points_[k].in_stab + mean_motion;
      }
    }
  }

  // Plausibility: a point's displacement from the first frame (stabilised frame) may differ from
  // its part's median displacement by at most the part's tolerance; farther, the block has slid
  // along an edge or onto another feature, and the point is pulled back onto that bound.
  const double iod = std::max(first_shape_.InterOcularDistance(), 1.0);
  for (landmarks::Part part : landmarks::kAllParts) {
    const auto idx = landmarks::PartPoints(part);
    std::vector<double> dx, dy;
    for (int i : idx) {
      const Eigen::Vector2d d = new_in_stab[static_cast<size_t>(i)] - first_shape_[i];
      dx.push_back(d.x());
      dy.push_back(d.y());
    }
    const auto median = [](std::vector<double> v) {
      std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
      return v[v.size() / 2];
    };
    const Eigen::Vector2d med(median(dx), median(dy));
    const bool loose = part == landmarks::Part::kJaw || part == landmarks::Part::kMouth;
    const double tol = iod * (loose ? options_.loose_part_tolerance : options_.part_tolerance);
    for (int i : idx) {
      const size_t k = static_cast<size_t>(i);
      if (IsReference(i)) continue;
      const Eigen::Vector2d off = new_in_stab[k] - first_shape_[i] - med;
      if (off.norm() > tol) {
        new_in_stab[k] = first_shape_[i] + med + off * (tol / off.norm());
        ncc[k] *= 0.5;  // implausible: report low confidence
      }
    }
  }

  // Shape constraint (BlockTrackerOptions::shape_tolerance_iod): the model's plausible face
  // closest to the matches, each weighted by its NCC^2 (a poorly matched block says little),
  // bounds how far any point may be from it. The eye corners stay: they define the frame.
  if (options_.shape_tolerance_iod > 0) {
    landmarks::Shape observed;
    std::array<double, kNumPoints> weight{};
    for (int i = 0; i < kNumPoints; ++i) {
      const size_t k = static_cast<size_t>(i);
      observed[i] = new_in_stab[k];
      const double c = std::max(0.05, std::clamp(ncc[k], 0.0, 1.0));
      weight[k] = c * c;
    }
    // 10 alternations of similarity and coefficients reach 1e-6 of the model frame (a
    // thousandth of a pixel here): enough for a bound of ~1 px.
    landmarks::PdmFitOptions fit_options;
    fit_options.max_iterations = 10;
    fit_options.tolerance = 1e-6;
    const auto model_fit = TrackerShapeModel().Fit(observed, weight, fit_options);
    const double tol = iod * options_.shape_tolerance_iod;
    for (int i = 0; i < kNumPoints; ++i) {
      if (IsReference(i)) continue;
      const size_t k = static_cast<size_t>(i);
      const Eigen::Vector2d off = new_in_stab[k] - model_fit.plausible_in_image[i];
      if (off.norm() > tol) new_in_stab[k] = model_fit.plausible_in_image[i] + off * (tol / off.norm());
    }
  }

  double sum_conf = 0.0;
  for (size_t k = 0; k < kNumPoints; ++k) {
    step.point_confidence[k] = std::clamp(ncc[k], 0.0, 1.0);
    sum_conf += step.point_confidence[k];
  }
  step.confidence = sum_conf / kNumPoints;
  double mean_ncc = 0.0;
  for (double v : ncc) mean_ncc += v;
  mean_ncc /= kNumPoints;

  // The inner eye corners' distance against the previous frame's (max_frame_scale_change).
  const double frame_scale = (ref_now[0] - ref_now[1]).norm() /
                             std::max((reference_in_image_[0] - reference_in_image_[1]).norm(), 1e-9);
  const bool scale_jump = std::abs(frame_scale - 1.0) > options_.max_frame_scale_change ||
                          std::abs(1.0 / std::max(frame_scale, 1e-9) - 1.0) >
                              options_.max_frame_scale_change;
  const bool lost =
      mean_ncc < options_.lost_mean_ncc || sum_first_ncc / kNumPoints < options_.lost_first_ncc ||
      (ncc[static_cast<size_t>(kReference[0])] < options_.lost_reference_ncc &&
       ncc[static_cast<size_t>(kReference[1])] < options_.lost_reference_ncc) ||
      worst_outside > options_.max_outside ||
      std::abs(scale_now - 1.0) > options_.max_scale_change ||
      std::abs(1.0 / std::max(scale_now, 1e-9) - 1.0) > options_.max_scale_change ||
      scale_jump;
  if (lost) {
    lost_ = true;
    step.success = false;
    return step;
  }

  for (int i = 0; i < kNumPoints; ++i) {
    PointState& p = points_[static_cast<size_t>(i)];
    const Eigen::Vector2d& now = new_in_stab[static_cast<size_t>(i)];
    p.velocity = IsReference(i) ? Eigen::Vector2d::Zero() : Eigen::Vector2d(now - p.in_stab);
    p.in_stab = now;
    step.shape_in_image[i] = landmarks::Apply(image_from_stab, now);
  }
  for (size_t j = 0; j < 2; ++j) {
    // Reference motion is measured in the previous stabilised frame; keep it there.
    reference_velocity_[j] = ref_now[j] - reference_in_image_[j];
    reference_in_image_[j] = ref_now[j];
    points_[static_cast<size_t>(kReference[j])].velocity =
        landmarks::Inverse(image_from_stab_).leftCols<2>() * reference_velocity_[j];
  }
  image_from_stab_ = image_from_stab;
  DeferTemplates(gray);
  tracked_frame_data_ = frame.data;
  last_shape_ = step.shape_in_image;
  last_confidence_ = step.point_confidence;
  last_first_ncc_ = first_ncc;
  step.stabilized_from_image = stab_from_image;
  step.success = true;
  return step;
}

std::array<double, kNumPoints> BlockTracker::FirstTemplateNcc(const cv::Mat& frame,
                                                              const landmarks::Shape& shape_in_image) {
  std::array<double, kNumPoints> ncc;
  ncc.fill(std::numeric_limits<double>::quiet_NaN());
  if (!started_ || lost_) return ncc;
  Require(frame.size() == size_, "tracker: frame size changed");
  const cv::Mat gray = ToGray(frame, false);  // the whole frame: a point may lie anywhere
  const Affine2d stab_from_image = landmarks::Inverse(image_from_stab_);
  const int block = options_.match.block;
  Patch patch;
  for (int i = 0; i < kNumPoints; ++i) {
    if (!shape_in_image[i].allFinite()) continue;
    const Eigen::Vector2d in_stab = landmarks::Apply(stab_from_image, shape_in_image[i]);
    SamplePatch(gray, PatchToImage(image_from_stab_, in_stab, block), block, &patch);
    ncc[static_cast<size_t>(i)] = Ncc(points_[static_cast<size_t>(i)].first, patch);
  }
  return ncc;
}

landmarks::Shape BlockTracker::FitTarget(const landmarks::Shape& fit_in_image) {
  if (!started_ || lost_ || !fit_in_image.AllFinite()) return fit_in_image;
  const RefitBiasOptions& b = options_.refit_bias;
  if (!b.enabled) return fit_in_image;
  const Affine2d stab_from_image = landmarks::Inverse(image_from_stab_);
  const double iod = first_shape_.InterOcularDistance();
  // Still averaging the offset (first b.average_refits fits since Start/Reacquire)?
  const bool learning = bias_samples_ < b.average_refits;
  const double n = static_cast<double>(bias_samples_) + 1.0;
  landmarks::Shape target = fit_in_image;
  for (int i = 0; i < kNumPoints; ++i) {
    const size_t k = static_cast<size_t>(i);
    const Eigen::Vector2d fit = landmarks::Apply(stab_from_image, fit_in_image[i]);
    const Eigen::Vector2d now = landmarks::Apply(stab_from_image, last_shape_[i]);
    Eigen::Vector2d& bias = fit_bias_in_stab_[k];
    if (learning) {
      bias += (now - fit - bias) / n;  // running mean of the disagreement
    } else if (last_first_ncc_[k] >= b.follow_min_ncc) {
      // The point looks as it did when it was given: the disagreement is the fit's error now.
      bias += b.follow_rate * (now - fit - bias);
    }
    // Offsets within the dead zone are the fit's frame-to-frame noise, not a convention: shrunk.
    const double dead = b.dead_zone_iod * iod;
    const Eigen::Vector2d offset = bias.norm() <= dead
                                       ? Eigen::Vector2d::Zero()
                                       : Eigen::Vector2d(bias * (1.0 - dead / bias.norm()));
    target[i] = landmarks::Apply(image_from_stab_, fit + offset);
  }
  if (learning) ++bias_samples_;
  return target;
}

void BlockTracker::SetShape(const cv::Mat& frame, const landmarks::Shape& shape_in_image,
                            double min_move_px) {
  if (!started_ || lost_ || !shape_in_image.AllFinite()) return;
  Require(frame.size() == size_, "tracker: frame size changed on correction");
  // The frame just tracked: its templates may come from the copy DeferTemplates made.
  const bool may_defer = templates_deferred_ && frame.data == tracked_frame_data_;
  cv::Mat gray;  // converted only if a template is sampled here
  const Affine2d stab_from_image = landmarks::Inverse(image_from_stab_);
  const BlockMatchOptions& m = options_.match;
  const bool pyramid = m.strategy == SearchStrategy::kPyramid;
  for (int i = 0; i < kNumPoints; ++i) {
    const size_t k = static_cast<size_t>(i);
    if ((shape_in_image[i] - last_shape_[i]).norm() < min_move_px) continue;
    PointState& p = points_[k];
    p.in_stab = landmarks::Apply(stab_from_image, shape_in_image[i]);
    if (IsReference(i)) {
      reference_in_image_[i == kReference[0] ? 0 : 1] = shape_in_image[i];
    }
    if (!(may_defer && DeferTemplate(p))) {
      p.prev_pending = false;
      if (gray.empty()) gray = ToGray(frame, true);  // its face region suffices
      SamplePatch(gray, PatchToImage(image_from_stab_, p.in_stab, m.block), m.block, &p.prev);
      if (pyramid) {
        SamplePatch(gray, PatchToImage(image_from_stab_, p.in_stab, HalfBlock(m), 2.0),
                    HalfBlock(m), &p.prev_half);
      }
    }
    last_shape_[i] = shape_in_image[i];
  }
}

TrackStep BlockTracker::Reacquire(const cv::Mat& frame, const landmarks::Shape& shape_in_image) {
  if (!started_) throw std::logic_error("BlockTracker::Reacquire before Start");
  const cv::Mat gray = ToGray(frame, false);
  Require(gray.size() == size_, "tracker: frame size changed on re-acquisition");
  Require(shape_in_image.AllFinite(), "tracker: re-detected points are not finite");
  const Affine2d stab_from_image = SimilarityFromTwoPoints(
      shape_in_image[kReference[0]], shape_in_image[kReference[1]], first_shape_[kReference[0]],
      first_shape_[kReference[1]], options_.stabilize_scale);
  image_from_stab_ = landmarks::Inverse(stab_from_image);
  TrackStep step;
  double sum = 0.0;
  for (int i = 0; i < kNumPoints; ++i) {
    PointState& p = points_[static_cast<size_t>(i)];
    p.in_stab = landmarks::Apply(stab_from_image, shape_in_image[i]);
    p.velocity.setZero();
  }
  UpdateTemplates(gray, image_from_stab_);
  for (int i = 0; i < kNumPoints; ++i) {
    const PointState& p = points_[static_cast<size_t>(i)];
    const double c = std::clamp(Ncc(p.first, p.prev), 0.0, 1.0);
    step.point_confidence[static_cast<size_t>(i)] = c;
    sum += c;
  }
  for (size_t j = 0; j < 2; ++j) {
    reference_in_image_[j] = shape_in_image[kReference[j]];
    reference_velocity_[j].setZero();
  }
  step.confidence = sum / kNumPoints;
  last_confidence_ = step.point_confidence;
  // The offset fit -> tracker is kept: the re-detected points are the detector's (the fit's
  // convention), and fit + offset, fused from the next frame on, brings the track back to the
  // given points' convention. Re-learning it from the first fits after a re-acquisition (until
  // session 6) took the blocks' error of those frames as the offset: annotated-slice-style given
  // tracks of the real clips had frames 24-25 % from dlib per frame right after one (lp_d14
  // frames 475 and 524); kept: lp_d14 worst 7.8 %, 0 frames > 10 % (tracking/README.md).
  step.shape_in_image = shape_in_image;
  step.stabilized_from_image = stab_from_image;
  step.success = true;
  last_shape_ = shape_in_image;
  lost_ = false;
  return step;
}

const landmarks::PointDistributionModel& TrackerShapeModel() {
  static const landmarks::PointDistributionModel model =
      landmarks::PointDistributionModel::Load(FindDataFile("shape_model_59.json"));
  return model;
}

}  // namespace expcap::tracking
