#include "expcap/viz/draw_shape.h"

#include <cmath>
#include <string>

#include "cairo_canvas.h"
#include "expcap/base/error.h"

namespace expcap::viz {
namespace {

using landmarks::Part;

bool Finite(const Eigen::Vector2d& p) { return std::isfinite(p.x()) && std::isfinite(p.y()); }

// Points far outside the image would overflow Cairo's fixed-point coordinates (24.8 bits); they
// are not drawn (they could not be seen anyway).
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
  internal::FrameSurface frame(image_bgr);
  cairo_t* cr = frame.cr();
  cairo_set_line_width(cr, options.line_width);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  // Labels: the OpenCV font scale of the options (Hershey simplex, cap height ~22 px at scale 1)
  // as a cap height, so existing callers keep their label size.
  const double label_px = options.label_scale * 22.0;
  for (Part part : landmarks::kAllParts) {
    const cv::Scalar c = options.colour ? *options.colour : PartColour(part);
    const Colour colour{static_cast<uint8_t>(c[2]), static_cast<uint8_t>(c[1]), static_cast<uint8_t>(c[0])};
    internal::SetColour(cr, colour);
    const auto idx = landmarks::PartPoints(part);
    if (options.contours && idx.size() >= 2) {
      const size_t n = idx.size();
      const size_t segments = landmarks::PartIsClosed(part) ? n : n - 1;
      for (size_t k = 0; k < segments; ++k) {
        const Eigen::Vector2d& a = shape[idx[k]];
        const Eigen::Vector2d& b = shape[idx[(k + 1) % n]];
        if (!Drawable(a, image_bgr) || !Drawable(b, image_bgr)) continue;
        cairo_move_to(cr, a.x(), a.y());
        cairo_line_to(cr, b.x(), b.y());
      }
      cairo_stroke(cr);
    }
    for (int i : idx) {
      const Eigen::Vector2d& p = shape[i];
      if (!Drawable(p, image_bgr)) continue;
      if (options.points) {
        cairo_new_sub_path(cr);
        cairo_arc(cr, p.x(), p.y(), options.point_radius, 0, 2 * M_PI);
        cairo_fill(cr);
      }
    }
    if (options.labels) {
      internal::Canvas canvas(cr);
      for (int i : idx) {
        const Eigen::Vector2d& p = shape[i];
        if (!Drawable(p, image_bgr)) continue;
        canvas.Text(std::to_string(i), {p.x() + options.point_radius + 1, p.y() - options.point_radius - 1},
                    label_px, colour, internal::HAlign::kLeft, internal::VAlign::kBaseline);
      }
    }
  }
  frame.Commit();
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
