// What `expcap animate` and `expcap caricature-video` share: the caricature options on the
// command line, and making the caricature of a face with its hair.
#pragma once

#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>

#include "expcap/caricature/caricature.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/landmarks/shape.h"
#include "expcap/viz/face_drawing.h"

namespace expcap::cli {

struct CaricatureCliOptions {
  caricature::CaricatureOptions options;
};

// --space, --shape, --arrangement.
void AddCaricatureOptions(CLI::App& cmd, std::string& space, CaricatureCliOptions& args);

struct MadeCaricature {
  caricature::Caricature caricature;
  landmarks::Shape in_image;                  // the caricature, the input's image pixels
  std::optional<viz::MaskLayer> hair_in_image;  // the hair warped onto it, when a photo was given
};

class CaricatureMaker {
 public:
  // `space`: an eigenspace file, or "" for the shipped one. Throws expcap::Error.
  CaricatureMaker(const std::string& space, const CaricatureCliOptions& args);
  // The caricature of `face_in_image`; with a non-empty `photo_bgr` (the image the points are
  // on) also its hair, extracted there and warped onto the caricature.
  MadeCaricature Make(const landmarks::Shape& face_in_image, const cv::Mat& photo_bgr) const;

 private:
  std::optional<caricature::Eigenspace> loaded_;
  const caricature::Eigenspace* space_;
  caricature::CaricatureOptions options_;
};

}  // namespace expcap::cli
