// Drawing an animation frame by frame with the caricature line drawing (viz/face_drawing.h), the
// page transform fixed once for the whole animation so that the face does not jitter, and the
// hair layer carried along with the head.
#pragma once

#include <optional>

#include <opencv2/core.hpp>

#include "expcap/animation/animate.h"
#include "expcap/viz/face_drawing.h"

namespace expcap::animation {

class AnimationRenderer {
 public:
  // `hair_in_image`: the hair mask placed in the caricature's image coordinates (for instance
  // caricature::WarpHair onto the caricature), or none. The page transform fits the bounding box
  // of every frame (and the hair), so the whole animation stays on the page. Throws
  // expcap::Error on bad options or an empty animation.
  AnimationRenderer(const Animation& animation, const viz::FaceDrawingOptions& options,
                    std::optional<viz::MaskLayer> hair_in_image = std::nullopt);

  // Frame k as an 8-bit BGR image of options' page size (plus, with `side_image_bgr`, that image
  // scaled to the page height on the left: the input video beside its caricature).
  cv::Mat Render(int k, const std::optional<cv::Mat>& side_image_bgr = std::nullopt) const;

  int num_frames() const { return static_cast<int>(animation_->frames.size()); }
  const landmarks::Affine2d& page_from_image() const { return page_from_image_; }

 private:
  const Animation* animation_;
  viz::FaceDrawingOptions options_;
  std::optional<viz::MaskLayer> hair_;
  landmarks::Affine2d page_from_image_;
};

}  // namespace expcap::animation
