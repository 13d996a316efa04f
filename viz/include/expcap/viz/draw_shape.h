// Drawing a 59-point shape onto a video frame or picture: points, part contours (closed for the
// eyes and mouth, landmarks::PartIsClosed), one colour per part, optional index labels, and an
// optional second shape (e.g. the reference) in a single other colour beneath it. Drawn with Cairo
// (antialiased) like everything in viz/.
#pragma once

#include <optional>

#include <opencv2/core.hpp>

#include "expcap/landmarks/scheme.h"
#include "expcap/landmarks/shape.h"

namespace expcap::viz {

struct DrawShapeOptions {
  bool points = true;            // a filled dot at each point
  bool contours = true;          // lines along each part's contour
  bool labels = false;           // the point index next to each point
  double point_radius = 2.5;     // pixels
  double line_width = 1.0;       // pixels
  double label_scale = 0.35;     // label size as an OpenCV font scale (cap height 22 px x scale)
  // Draw every part in this colour (BGR) instead of the per-part colours.
  std::optional<cv::Scalar> colour;
  void Check() const;  // throws Error for a non-positive radius/width/scale
};

// BGR colour of a part (distinct, readable on skin and on white).
cv::Scalar PartColour(landmarks::Part part);

// Draws `shape_in_image` (pixel coordinates of `image_bgr`) onto the 8-bit, 3-channel image.
// Non-finite points are skipped with their contour segments (a lost frame draws nothing).
// Throws Error for an empty or non-BGR image.
void DrawShape(cv::Mat& image_bgr, const landmarks::Shape& shape_in_image,
               const DrawShapeOptions& options = {});

// Draws `reference_in_image` first, in `reference_colour` (default white), then `shape_in_image`
// with `options` on top.
void DrawShapeWithReference(cv::Mat& image_bgr, const landmarks::Shape& shape_in_image,
                            const landmarks::Shape& reference_in_image,
                            const DrawShapeOptions& options = {},
                            cv::Scalar reference_colour = cv::Scalar(255, 255, 255));

}  // namespace expcap::viz
