#include "expcap/animation/render.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "expcap/base/error.h"

namespace expcap::animation {

namespace {

// The corners of the bounding box of every frame's points and of the hair mask's inside (each
// mask corner mapped through each frame's head motion), as a shape with two finite points: what
// viz::FitPageFromShape fits to the page.
landmarks::Shape BoundingShape(const Animation& a, const std::optional<viz::MaskLayer>& hair) {
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  auto extend = [&](const Eigen::Vector2d& p) {
    if (!p.allFinite()) return;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  std::vector<Eigen::Vector2d> hair_corners;
  if (hair) {
    cv::Rect box = cv::boundingRect(hair->mask > 127);
    if (box.area() > 0) {
      for (double x : {box.x - 0.5, box.x + box.width - 0.5}) {
        for (double y : {box.y - 0.5, box.y + box.height - 0.5}) {
          hair_corners.push_back(landmarks::Apply(hair->shape_from_mask, Eigen::Vector2d(x, y)));
        }
      }
    }
  }
  for (const AnimationFrame& f : a.frames) {
    for (int i = 0; i < landmarks::kNumPoints; ++i) extend(f.in_image[i]);
    for (const Eigen::Vector2d& c : hair_corners) extend(landmarks::Apply(f.head_in_image, c));
  }
  landmarks::Shape s;  // all NaN but two
  s[0] = lo;
  s[1] = hi;
  return s;
}

}  // namespace

AnimationRenderer::AnimationRenderer(const Animation& animation,
                                     const viz::FaceDrawingOptions& options,
                                     std::optional<viz::MaskLayer> hair_in_image)
    : animation_(&animation), options_(options), hair_(std::move(hair_in_image)) {
  options_.Check();
  Require(!animation.frames.empty(), "rendering an animation: it has no frames");
  if (hair_) hair_->Check();
  // The drawing's own fit, on the box of the whole animation (the hair is part of the box).
  page_from_image_ = viz::FitPageFromShape(BoundingShape(animation, hair_), options_);
}

cv::Mat AnimationRenderer::Render(int k, const std::optional<cv::Mat>& side_image_bgr) const {
  Require(k >= 0 && k < num_frames(), "rendering an animation: frame " + std::to_string(k) +
                                          " is not in 0.." + std::to_string(num_frames() - 1));
  const AnimationFrame& f = animation_->frames[static_cast<size_t>(k)];
  viz::FaceDrawingExtras extras;
  extras.page_from_shape = page_from_image_;
  extras.side_image_bgr = side_image_bgr;
  if (hair_) {
    viz::MaskLayer moved = *hair_;
    moved.shape_from_mask = landmarks::Compose(f.head_in_image, hair_->shape_from_mask);
    extras.hair = std::move(moved);
  }
  return viz::RenderFaceDrawing(f.in_image, options_, extras);
}

}  // namespace expcap::animation
