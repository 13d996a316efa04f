#include "expcap/viz/draw_shape.h"

#include <cmath>
#include <string>

#include <opencv2/imgproc.hpp>

#include "expcap/base/error.h"

namespace expcap::viz {
namespace {

using landmarks::Part;

constexpr int kShift = 4;  // sub-pixel drawing: coordinates in 1/16 pixel
constexpr double kFixed = 1 << kShift;

bool Finite(const Eigen::Vector2d& p) { return std::isfinite(p.x()) && std::isfinite(p.y()); }

cv::Point Fixed(const Eigen::Vector2d& p) {
  return {static_cast<int>(std::lround(p.x() * kFixed)), static_cast<int>(std::lround(p.y() * kFixed))};
}

// Points far outside the image would overflow OpenCV's fixed-point coordinates; they are not
// drawn (they could not be seen anyway).
bool Drawable(const Eigen::Vector2d& p, const cv::Mat& image) {
  const double margin = 4.0 * (image.cols + image.rows);
  return Finite(p) && std::abs(p.x()) < margin && std::abs(p.y()) < margin;
}

}  // namespace

void DrawShapeOptions::Check() const {
  Require(std::isfinite(point_radius) && point_radius > 0, "draw shape: point radius must be > 0");
  Require(std::isfinite(line_width) && line_width > 0, "draw shape: line width must be > 0");
  Require(std::isfinite(label_scale) && label_scale > 0, "draw shape: label scale must be > 0");
  if (colour) {
    for (int c = 0; c < 3; ++c) {
      Require((*colour)[c] >= 0 && (*colour)[c] <= 255, "draw shape: colour components must be 0..255");
    }
  }
}

cv::Scalar PartColour(Part part) {
  switch (part) {
    case Part::kJaw: return {230, 200, 40};        // light blue
    case Part::kBrowLeft: return {40, 160, 255};   // orange
    case Part::kBrowRight: return {40, 160, 255};
    case Part::kNose: return {60, 220, 60};        // green
    case Part::kEyeLeft: return {255, 80, 200};    // violet
    case Part::kEyeRight: return {255, 80, 200};
    case Part::kMouth: return {60, 60, 240};       // red
  }
  return {255, 255, 255};
}

void DrawShape(cv::Mat& image_bgr, const landmarks::Shape& shape, const DrawShapeOptions& options) {
  options.Check();
  Require(!image_bgr.empty(), "draw shape: the image is empty");
  Require(image_bgr.type() == CV_8UC3, "draw shape: expected an 8-bit BGR image, got type " +
                                           std::to_string(image_bgr.type()));
  const int thickness = std::max(1, static_cast<int>(std::lround(options.line_width)));
  for (Part part : landmarks::kAllParts) {
    const cv::Scalar colour = options.colour ? *options.colour : PartColour(part);
    const auto idx = landmarks::PartPoints(part);
    if (options.contours && idx.size() >= 2) {
      const size_t n = idx.size();
      const size_t segments = landmarks::PartIsClosed(part) ? n : n - 1;
      for (size_t k = 0; k < segments; ++k) {
        const Eigen::Vector2d& a = shape[idx[k]];
        const Eigen::Vector2d& b = shape[idx[(k + 1) % n]];
        if (!Drawable(a, image_bgr) || !Drawable(b, image_bgr)) continue;
        cv::line(image_bgr, Fixed(a), Fixed(b), colour, thickness, cv::LINE_AA, kShift);
      }
    }
    for (int i : idx) {
      const Eigen::Vector2d& p = shape[i];
      if (!Drawable(p, image_bgr)) continue;
      if (options.points) {
        cv::circle(image_bgr, Fixed(p), static_cast<int>(std::lround(options.point_radius * kFixed)),
                   colour, cv::FILLED, cv::LINE_AA, kShift);
      }
      if (options.labels) {
        const cv::Point at(static_cast<int>(std::lround(p.x() + options.point_radius + 1)),
                           static_cast<int>(std::lround(p.y() - options.point_radius - 1)));
        cv::putText(image_bgr, std::to_string(i), at, cv::FONT_HERSHEY_SIMPLEX, options.label_scale,
                    colour, 1, cv::LINE_AA);
      }
    }
  }
}

void DrawShapeWithReference(cv::Mat& image_bgr, const landmarks::Shape& shape,
                            const landmarks::Shape& reference, const DrawShapeOptions& options,
                            cv::Scalar reference_colour) {
  DrawShapeOptions ref_options = options;
  ref_options.colour = reference_colour;
  ref_options.labels = false;
  DrawShape(image_bgr, reference, ref_options);
  DrawShape(image_bgr, shape, options);
}

}  // namespace expcap::viz
