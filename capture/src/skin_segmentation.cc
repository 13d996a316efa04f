#include "expcap/capture/skin_segmentation.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/imgproc.hpp>

#include "expcap/base/error.h"

namespace expcap::capture {
namespace {

void RequireBgr8(const cv::Mat& bgr, const char* what) {
  Require(!bgr.empty(), std::string(what) + ": empty image");
  Require(bgr.type() == CV_8UC3, std::string(what) + ": expected an 8-bit BGR image (CV_8UC3), got type " +
                                     std::to_string(bgr.type()));
}

// Sample statistics of chroma pairs with optional weights (1 = used, 0 = trimmed).
struct ChromaStats {
  cv::Vec2d mean;
  cv::Matx22d covariance;
  int count = 0;
};

ChromaStats ComputeStats(const std::vector<cv::Vec2d>& samples, const std::vector<unsigned char>& used) {
  ChromaStats s;
  double sx = 0, sy = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!used[i]) continue;
    sx += samples[i][0];
    sy += samples[i][1];
    ++s.count;
  }
  if (s.count == 0) return s;
  s.mean = cv::Vec2d(sx / s.count, sy / s.count);
  double cxx = 0, cxy = 0, cyy = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!used[i]) continue;
    const double dx = samples[i][0] - s.mean[0], dy = samples[i][1] - s.mean[1];
    cxx += dx * dx;
    cxy += dx * dy;
    cyy += dy * dy;
  }
  const double n = std::max(1, s.count - 1);
  s.covariance = cv::Matx22d(cxx / n, cxy / n, cxy / n, cyy / n);
  return s;
}

// Clamps the eigenvalues of a symmetric 2x2 matrix from below (variance floor, 8-bit units^2).
cv::Matx22d FloorEigenvalues(const cv::Matx22d& c, double min_variance) {
  cv::Mat values, vectors;
  cv::eigen(cv::Mat(c), values, vectors);  // rows of `vectors` are eigenvectors
  cv::Matx22d out = cv::Matx22d::zeros();
  for (int k = 0; k < 2; ++k) {
    const double lambda = std::max(values.at<double>(k), min_variance);
    const cv::Vec2d v(vectors.at<double>(k, 0), vectors.at<double>(k, 1));
    out += lambda * cv::Matx22d(v[0] * v[0], v[0] * v[1], v[1] * v[0], v[1] * v[1]);
  }
  return out;
}

// Collects (Cr, Cb) of the pixels where `region` (CV_8U, image size) is non-zero and luma is in
// range, then fits a Gaussian robustly (iterative trimming).
SkinModel FitFromRegion(const cv::Mat& bgr, const cv::Mat& region, const SkinModelOptions& o,
                        const std::string& what);

}  // namespace

void SkinModelOptions::Check() const {
  Require(inner_fraction > 0.0 && inner_fraction <= 1.0,
          "skin model: inner_fraction must be in (0, 1], got " + std::to_string(inner_fraction));
  Require(std::isfinite(inner_shift_down) && std::abs(inner_shift_down) < 0.5,
          "skin model: inner_shift_down must be in (-0.5, 0.5), got " + std::to_string(inner_shift_down));
  Require(min_luma >= 0 && max_luma <= 255 && min_luma < max_luma,
          "skin model: need 0 <= min_luma < max_luma <= 255, got " + std::to_string(min_luma) + ", " +
              std::to_string(max_luma));
  Require(trim_mahalanobis > 0.5 && std::isfinite(trim_mahalanobis),
          "skin model: trim_mahalanobis must be > 0.5, got " + std::to_string(trim_mahalanobis));
  Require(trim_iterations >= 0 && trim_iterations <= 20,
          "skin model: trim_iterations must be in 0..20, got " + std::to_string(trim_iterations));
  Require(min_sigma > 0.0 && std::isfinite(min_sigma),
          "skin model: min_sigma must be > 0, got " + std::to_string(min_sigma));
  Require(accept_mahalanobis > 0.0 && std::isfinite(accept_mahalanobis),
          "skin model: accept_mahalanobis must be > 0, got " + std::to_string(accept_mahalanobis));
  Require(min_pixels >= 3, "skin model: min_pixels must be >= 3, got " + std::to_string(min_pixels));
}

void SegmentOptions::Check() const {
  Require(work_max_side >= 32 && work_max_side <= 4096,
          "segmentation: work_max_side must be in 32..4096, got " + std::to_string(work_max_side));
  Require(open_radius >= 0 && open_radius <= 20,
          "segmentation: open_radius must be in 0..20, got " + std::to_string(open_radius));
  Require(close_radius >= 0 && close_radius <= 20,
          "segmentation: close_radius must be in 0..20, got " + std::to_string(close_radius));
  Require(min_face_fraction >= 0.0 && min_face_fraction < 1.0,
          "segmentation: min_face_fraction must be in [0, 1), got " + std::to_string(min_face_fraction));
  Require(restrict_margin >= 0.0 && restrict_margin <= 5.0,
          "segmentation: restrict_margin must be in [0, 5], got " + std::to_string(restrict_margin));
  Require(previous_box_margin >= 0.0 && previous_box_margin <= 2.0,
          "segmentation: previous_box_margin must be in [0, 2], got " +
              std::to_string(previous_box_margin));
}

SkinModel::SkinModel(const cv::Vec2d& mean, const cv::Matx22d& covariance, double accept_mahalanobis,
                     int min_luma, int max_luma)
    : mean_(mean),
      covariance_(covariance),
      inverse_covariance_(covariance.inv()),
      min_luma_(min_luma),
      max_luma_(max_luma),
      lut_(256, 256, CV_8U) {
  const double accept2 = accept_mahalanobis * accept_mahalanobis;
  for (int cr = 0; cr < 256; ++cr) {
    auto* row = lut_.ptr<unsigned char>(cr);
    for (int cb = 0; cb < 256; ++cb) row[cb] = Mahalanobis2(cr, cb) < accept2 ? 255 : 0;
  }
}

SkinModel SkinModel::FromGaussian(const cv::Vec2d& mean, const cv::Matx22d& covariance,
                                  double accept_mahalanobis, int min_luma, int max_luma) {
  Require(std::isfinite(mean[0]) && std::isfinite(mean[1]), "skin model: non-finite chroma mean");
  const double det = covariance(0, 0) * covariance(1, 1) - covariance(0, 1) * covariance(1, 0);
  Require(std::isfinite(det) && covariance(0, 0) > 0 && det > 0 &&
              std::abs(covariance(0, 1) - covariance(1, 0)) <= 1e-9 * (1 + std::abs(covariance(0, 1))),
          "skin model: chroma covariance must be symmetric positive definite");
  Require(accept_mahalanobis > 0 && std::isfinite(accept_mahalanobis),
          "skin model: accept_mahalanobis must be > 0, got " + std::to_string(accept_mahalanobis));
  Require(min_luma >= 0 && max_luma <= 255 && min_luma < max_luma,
          "skin model: need 0 <= min_luma < max_luma <= 255");
  return SkinModel(mean, covariance, accept_mahalanobis, min_luma, max_luma);
}

double SkinModel::Mahalanobis2(double cr, double cb) const {
  const cv::Vec2d d(cr - mean_[0], cb - mean_[1]);
  return d.dot(inverse_covariance_ * d);
}

SkinModel SkinModel::Generic() {
  // Gaussian over the usual skin cluster in 8-bit YCrCb (Cr ~133..173, Cb ~77..127, after
  // Chai & Ngan 1999; the learned models of the real clips in shared/data have means Cr 145..165,
  // Cb 99..116), with the negative Cr-Cb correlation of skin tones; sigma in 8-bit units.
  // Grey (128, 128) lies on the extension of the cluster's long axis, so the spread is kept
  // small enough that neutral walls stay outside the accept threshold (Mahalanobis ~3.4).
  const double sigma_cr = 8.0, sigma_cb = 10.0, rho = -0.3;
  const cv::Matx22d cov(sigma_cr * sigma_cr, rho * sigma_cr * sigma_cb, rho * sigma_cr * sigma_cb,
                        sigma_cb * sigma_cb);
  const SkinModelOptions defaults;
  return FromGaussian(cv::Vec2d(153.0, 105.0), cov, defaults.accept_mahalanobis, defaults.min_luma,
                      defaults.max_luma);
}

namespace {

SkinModel FitFromRegion(const cv::Mat& bgr, const cv::Mat& region, const SkinModelOptions& o,
                        const std::string& what) {
  cv::Mat ycrcb;
  cv::cvtColor(bgr, ycrcb, cv::COLOR_BGR2YCrCb);
  std::vector<cv::Vec2d> samples;
  for (int y = 0; y < ycrcb.rows; ++y) {
    const auto* px = ycrcb.ptr<cv::Vec3b>(y);
    const auto* in = region.ptr<unsigned char>(y);
    for (int x = 0; x < ycrcb.cols; ++x) {
      if (!in[x] || px[x][0] < o.min_luma || px[x][0] > o.max_luma) continue;
      samples.emplace_back(px[x][1], px[x][2]);
    }
  }
  Require(static_cast<int>(samples.size()) >= o.min_pixels,
          what + ": only " + std::to_string(samples.size()) + " usable pixels (need " +
              std::to_string(o.min_pixels) + "); is the face region right and not too dark?");
  std::vector<unsigned char> used(samples.size(), 1);
  const double min_variance = o.min_sigma * o.min_sigma;
  ChromaStats stats = ComputeStats(samples, used);
  cv::Matx22d cov = FloorEigenvalues(stats.covariance, min_variance);
  const double trim2 = o.trim_mahalanobis * o.trim_mahalanobis;
  for (int it = 0; it < o.trim_iterations; ++it) {
    const cv::Matx22d inv = cov.inv();
    for (size_t i = 0; i < samples.size(); ++i) {
      const cv::Vec2d d = samples[i] - stats.mean;
      used[i] = d.dot(inv * d) < trim2 ? 1 : 0;
    }
    const ChromaStats next = ComputeStats(samples, used);
    if (next.count < o.min_pixels) break;  // keep the last fit with enough support
    stats = next;
    cov = FloorEigenvalues(stats.covariance, min_variance);
  }
  // Trimming at k sigma shrinks the sample covariance of a Gaussian; undo that so the accept
  // threshold keeps its meaning (variance of a 2-D Gaussian truncated at radius k: factor
  // 1 - k^2 e^{-k^2/2} / (2 (1 - e^{-k^2/2}))).
  if (o.trim_iterations > 0) {
    const double k2 = trim2;
    const double e = std::exp(-k2 / 2.0);
    const double factor = 1.0 - k2 * e / (2.0 * (1.0 - e));
    if (factor > 0.05) cov = FloorEigenvalues(cov * (1.0 / factor), min_variance);
  }
  return SkinModel::FromGaussian(stats.mean, cov, o.accept_mahalanobis, o.min_luma, o.max_luma);
}

}  // namespace

SkinModel SkinModel::Learn(const cv::Mat& bgr, const cv::Rect& face_box_in_image,
                           const SkinModelOptions& options) {
  options.Check();
  RequireBgr8(bgr, "skin model");
  Require(face_box_in_image.width > 0 && face_box_in_image.height > 0,
          "skin model: empty face box");
  const double w = face_box_in_image.width * options.inner_fraction;
  const double h = face_box_in_image.height * options.inner_fraction;
  const double cx = face_box_in_image.x + face_box_in_image.width / 2.0;
  const double cy = face_box_in_image.y + face_box_in_image.height * (0.5 + options.inner_shift_down);
  cv::Rect inner(static_cast<int>(std::lround(cx - w / 2)), static_cast<int>(std::lround(cy - h / 2)),
                 std::max(1, static_cast<int>(std::lround(w))), std::max(1, static_cast<int>(std::lround(h))));
  inner &= cv::Rect(0, 0, bgr.cols, bgr.rows);
  Require(inner.area() > 0, "skin model: face box (" + std::to_string(face_box_in_image.x) + "," +
                                std::to_string(face_box_in_image.y) + " " +
                                std::to_string(face_box_in_image.width) + "x" +
                                std::to_string(face_box_in_image.height) + ") lies outside the " +
                                std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) + " image");
  cv::Mat region = cv::Mat::zeros(bgr.size(), CV_8U);
  region(inner).setTo(255);
  return FitFromRegion(bgr, region, options, "skin model");
}

SkinModel SkinModel::LearnFromPolygon(const cv::Mat& bgr,
                                      const std::vector<cv::Point2f>& face_polygon_in_image,
                                      const SkinModelOptions& options) {
  options.Check();
  RequireBgr8(bgr, "skin model");
  Require(face_polygon_in_image.size() >= 3,
          "skin model: face polygon needs at least 3 points, got " +
              std::to_string(face_polygon_in_image.size()));
  cv::Point2d c(0, 0);
  for (const auto& p : face_polygon_in_image) {
    Require(std::isfinite(p.x) && std::isfinite(p.y), "skin model: face polygon has a non-finite point");
    c += cv::Point2d(p.x, p.y);
  }
  c *= 1.0 / static_cast<double>(face_polygon_in_image.size());
  std::vector<cv::Point> shrunk;
  shrunk.reserve(face_polygon_in_image.size());
  for (const auto& p : face_polygon_in_image) {
    const cv::Point2d q = c + options.inner_fraction * (cv::Point2d(p.x, p.y) - c);
    shrunk.emplace_back(static_cast<int>(std::lround(q.x)), static_cast<int>(std::lround(q.y)));
  }
  std::vector<cv::Point> hull;
  cv::convexHull(shrunk, hull);
  cv::Mat region = cv::Mat::zeros(bgr.size(), CV_8U);
  cv::fillConvexPoly(region, hull, cv::Scalar(255));
  return FitFromRegion(bgr, region, options, "skin model");
}

namespace {

// Classifies each pixel of an 8-bit YCrCb image through the model's lookup table.
void ClassifyYCrCb(const cv::Mat& ycrcb, const SkinModel& model, cv::Mat* skin) {
  skin->create(ycrcb.size(), CV_8U);
  const cv::Mat& lut = model.lut();
  const int lo = model.min_luma(), hi = model.max_luma();
  for (int y = 0; y < ycrcb.rows; ++y) {
    const auto* px = ycrcb.ptr<cv::Vec3b>(y);
    auto* out = skin->ptr<unsigned char>(y);
    for (int x = 0; x < ycrcb.cols; ++x) {
      const int luma = px[x][0];
      out[x] = (luma < lo || luma > hi) ? 0 : lut.at<unsigned char>(px[x][1], px[x][2]);
    }
  }
}

// Fills the holes of a binary mask (CV_8U, 0/255): background is what a flood fill from the
// border reaches; everything else becomes foreground.
void FillHoles(cv::Mat* mask) {
  cv::Mat padded;
  cv::copyMakeBorder(*mask, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::floodFill(padded, cv::Point(0, 0), cv::Scalar(128));
  cv::Mat inner = padded(cv::Rect(1, 1, mask->cols, mask->rows));
  // 128 = reached background; 0 = unreachable hole; 255 = foreground.
  cv::compare(inner, 128, *mask, cv::CMP_NE);
}

}  // namespace

double SkinFractionInBox(const cv::Mat& bgr, const SkinModel& model, const cv::Rect& box_in_image) {
  RequireBgr8(bgr, "skin fraction");
  const cv::Rect box = box_in_image & cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (box.area() <= 0) return 0.0;
  constexpr int kMaxSamples = 48;
  const int step_x = std::max(1, box.width / kMaxSamples), step_y = std::max(1, box.height / kMaxSamples);
  const cv::Mat& lut = model.lut();
  int skin = 0, total = 0;
  for (int y = box.y + step_y / 2; y < box.y + box.height; y += step_y) {
    const auto* row = bgr.ptr<cv::Vec3b>(y);
    for (int x = box.x + step_x / 2; x < box.x + box.width; x += step_x) {
      // Same conversion as cv::COLOR_BGR2YCrCb for 8-bit (ITU-R BT.601, offset 128).
      const double b = row[x][0], g = row[x][1], r = row[x][2];
      const double luma = 0.299 * r + 0.587 * g + 0.114 * b;
      const int cr = std::clamp(static_cast<int>(std::lround((r - luma) * 0.713 + 128.0)), 0, 255);
      const int cb = std::clamp(static_cast<int>(std::lround((b - luma) * 0.564 + 128.0)), 0, 255);
      ++total;
      if (luma >= model.min_luma() && luma <= model.max_luma() && lut.at<unsigned char>(cr, cb)) ++skin;
    }
  }
  return total > 0 ? static_cast<double>(skin) / total : 0.0;
}

cv::Mat ClassifySkin(const cv::Mat& bgr, const SkinModel& model) {
  RequireBgr8(bgr, "skin classification");
  cv::Mat ycrcb, skin;
  cv::cvtColor(bgr, ycrcb, cv::COLOR_BGR2YCrCb);
  ClassifyYCrCb(ycrcb, model, &skin);
  return skin;
}

FaceMask SegmentFace(const cv::Mat& bgr, const SkinModel& model, const SegmentOptions& options,
                     const std::optional<cv::Rect>& previous_box_in_image) {
  options.Check();
  RequireBgr8(bgr, "face segmentation");
  FaceMask result;
  result.mask = cv::Mat::zeros(bgr.size(), CV_8U);

  // Work at reduced resolution, by an integer factor (the face is large; OpenCV's area
  // averaging has a fast path for integer factors). The last rows/columns that do not fill a
  // whole block are left out of the mask. The mask is scaled back with a smooth (bilinear,
  // thresholded) interpolation so its outline does not become blocky.
  const int max_side = std::max(bgr.cols, bgr.rows);
  const int factor = std::max(1, (max_side + options.work_max_side - 1) / options.work_max_side);
  const cv::Rect covered(0, 0, bgr.cols / factor * factor, bgr.rows / factor * factor);
  Require(covered.area() > 0, "face segmentation: image of " + std::to_string(bgr.cols) + "x" +
                                  std::to_string(bgr.rows) + " pixels is too small");
  cv::Mat small;
  if (factor > 1) {
    cv::resize(bgr(covered), small, cv::Size(covered.width / factor, covered.height / factor), 0, 0,
               cv::INTER_AREA);
  } else {
    small = bgr;
  }
  const double sx = 1.0 / factor, sy = 1.0 / factor;

  cv::Mat ycrcb, skin;
  cv::cvtColor(small, ycrcb, cv::COLOR_BGR2YCrCb);
  ClassifyYCrCb(ycrcb, model, &skin);
  if (options.open_radius > 0) {
    const int k = 2 * options.open_radius + 1;
    cv::morphologyEx(skin, skin, cv::MORPH_OPEN,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  }
  if (options.close_radius > 0) {
    const int k = 2 * options.close_radius + 1;
    cv::morphologyEx(skin, skin, cv::MORPH_CLOSE,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  }

  if (previous_box_in_image && previous_box_in_image->area() > 0 && options.restrict_to_previous) {
    // A face moves little between frames: skin far from where it was (walls, hands, other
    // people) is not this face. Restricting the search keeps a skin-coloured background from
    // merging with the face component.
    const cv::Rect& p = *previous_box_in_image;
    const double m = options.restrict_margin;
    cv::Rect window(static_cast<int>(std::floor((p.x - m * p.width) * sx)),
                    static_cast<int>(std::floor((p.y - m * p.height) * sy)),
                    static_cast<int>(std::ceil((1 + 2 * m) * p.width * sx)),
                    static_cast<int>(std::ceil((1 + 2 * m) * p.height * sy)));
    window &= cv::Rect(0, 0, skin.cols, skin.rows);
    cv::Mat keep = cv::Mat::zeros(skin.size(), CV_8U);
    if (window.area() > 0) keep(window).setTo(255);
    cv::bitwise_and(skin, keep, skin);
  }

  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(skin, labels, stats, centroids, 8, CV_32S);
  int best = -1;
  if (previous_box_in_image && previous_box_in_image->area() > 0) {
    // The component with the most pixels inside the (grown) previous box.
    const cv::Rect& p = *previous_box_in_image;
    const double mx = p.width * options.previous_box_margin, my = p.height * options.previous_box_margin;
    cv::Rect grown(static_cast<int>(std::floor((p.x - mx) * sx)), static_cast<int>(std::floor((p.y - my) * sy)),
                   static_cast<int>(std::ceil((p.width + 2 * mx) * sx)),
                   static_cast<int>(std::ceil((p.height + 2 * my) * sy)));
    grown &= cv::Rect(0, 0, labels.cols, labels.rows);
    std::vector<int> inside(static_cast<size_t>(n), 0);
    for (int y = grown.y; y < grown.y + grown.height; ++y) {
      const int* row = labels.ptr<int>(y);
      for (int x = grown.x; x < grown.x + grown.width; ++x) ++inside[static_cast<size_t>(row[x])];
    }
    int best_count = 0;
    for (int i = 1; i < n; ++i) {
      if (inside[static_cast<size_t>(i)] > best_count) {
        best_count = inside[static_cast<size_t>(i)];
        best = i;
      }
    }
  } else {
    int best_area = 0;
    for (int i = 1; i < n; ++i) {
      const int area = stats.at<int>(i, cv::CC_STAT_AREA);
      if (area > best_area) {
        best_area = area;
        best = i;
      }
    }
  }
  if (best < 0) return result;
  const double area_fraction =
      static_cast<double>(stats.at<int>(best, cv::CC_STAT_AREA)) / static_cast<double>(labels.total());
  if (area_fraction < options.min_face_fraction) return result;

  cv::Mat component;
  cv::compare(labels, best, component, cv::CMP_EQ);
  if (options.fill_holes) FillHoles(&component);
  if (options.convex_hull) {
    std::vector<cv::Point> points, hull;
    cv::findNonZero(component, points);
    cv::convexHull(points, hull);
    cv::fillConvexPoly(component, hull, cv::Scalar(255));
  }

  if (factor > 1) {
    cv::Mat up;
    cv::resize(component, up, covered.size(), 0, 0, cv::INTER_LINEAR);
    cv::Mat target = result.mask(covered);
    cv::threshold(up, target, 127, 255, cv::THRESH_BINARY);
  } else {
    result.mask = component;
  }
  result.box = cv::boundingRect(result.mask);
  result.skin_fraction = static_cast<double>(cv::countNonZero(result.mask)) / static_cast<double>(result.mask.total());
  result.face_present = result.box.area() > 0;
  return result;
}

}  // namespace expcap::capture
