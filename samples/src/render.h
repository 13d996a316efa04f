// Private: the per-person images a clip is rendered from, all drawn once per ClipGenerator.
// Texture frame: face frame scaled by the clip's base scale and shifted so the texture's top-left
// pixel centre is (0, 0): texture = scale * face + offset.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "expcap/landmarks/shape.h"
#include "expcap/samples/synthetic.h"

namespace expcap::samples::internal {

struct TextureFrame {
  double scale = 1.0;           // texture pixels per face-frame pixel
  double unit = 100.0;          // texture pixels per mean-face IOD (face_scale_px * scale)
  cv::Point2d offset;           // texture position of the face-frame origin
  cv::Size size;                // texture size
  cv::Point2d FromFace(const Eigen::Vector2d& p) const {
    return {scale * p.x() + offset.x, scale * p.y() + offset.y};
  }
};

struct PersonImages {
  cv::Mat head_bgra;  // skin, features, hair, ears, neck, shirt; alpha 0 elsewhere (CV_8UC4)
  cv::Mat eyeballs;   // sclera, iris, pupil around both eyes (CV_8UC3), shown inside eye outlines
  cv::Mat cavity;     // mouth interior and upper teeth (CV_8UC3), shown inside the inner lips
  // Hair coverage as a texture of its own: colour white, alpha = hair opacity (CV_8UC4), warped
  // like head_bgra to give the exact hair region of a frame (ground truth for hair extraction).
  cv::Mat hair_bgra;
};

// Everything about the head that moves with the face, rendered for `person` in `frame`.
PersonImages RenderPersonImages(const Person& person, const TextureFrame& frame);

// A static, textured, non-skin background of `size` (CV_8UC3).
cv::Mat RenderBackground(const Person& person, cv::Size size, uint64_t seed);

}  // namespace expcap::samples::internal
