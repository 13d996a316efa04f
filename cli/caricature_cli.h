// What `expcap animate` and `expcap caricature-video` share: making the caricature of a face
// (the caricature command's flags, caricature_flags.h) with its hair.
#pragma once

#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>

#include "expcap/caricature/caricature.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/landmarks/shape.h"
#include "expcap/viz/face_drawing.h"
#include "caricature_flags.h"

namespace expcap::cli {

struct MadeCaricature {
  caricature::Caricature caricature;
  landmarks::Shape in_image;                  // the caricature, the input's image pixels
  std::optional<viz::MaskLayer> hair_in_image;  // the hair warped onto it, when a photo was given
};

class CaricatureMaker {
 public:
  // The flags' eigenspace (--space, or the shipped one) and options. Throws expcap::Error.
  explicit CaricatureMaker(const CaricatureFlags& flags);
  CaricatureMaker(const CaricatureMaker&) = delete;  // space_ may point into loaded_
  CaricatureMaker& operator=(const CaricatureMaker&) = delete;
  // The caricature of `face_in_image`; with a non-empty `photo_bgr` (the image the points are
  // on) also its hair, extracted there and warped onto the caricature.
  MadeCaricature Make(const landmarks::Shape& face_in_image, const cv::Mat& photo_bgr) const;

 private:
  caricature::Eigenspace loaded_;
  const caricature::Eigenspace* space_;
  caricature::CaricatureOptions options_;
};

}  // namespace expcap::cli
