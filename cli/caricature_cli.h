// The caricature flags and the making of a caricature that `expcap caricature`, `speak`, `animate`
// and `caricature-video` share: the flags registered once and parsed into
// caricature::CaricatureOptions once (paper 3), so every command makes the same caricature of a
// face from the same flags; the caricature with its hair (CaricatureMaker); and the single face a
// command is given, read like `caricature` reads one (face_inputs.h).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>

#include "expcap/caricature/caricature.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/landmarks/shape.h"
#include "expcap/viz/face_drawing.h"
#include "face_inputs.h"

namespace expcap::cli {


struct CaricatureFlags {
  std::string space;               // --space; empty: the shipped eigenspace
  std::vector<std::string> parts;  // --part NAME=K
  std::string rule = "sigma";      // --rule
  bool no_adjust = false;          // --no-adjust
  caricature::CaricatureOptions options;  // --shape, --arrangement, --threshold, --full, ...
};

// Adds --space, --shape, --arrangement, --part, --rule, --threshold, --full,
// --zero-below-threshold and --no-adjust to `cmd`, writing into `flags` (which must outlive it).
void AddCaricatureFlags(CLI::App* cmd, CaricatureFlags* flags);

// The options the flags ask for (parts and rule parsed, Check()ed); throws expcap::Error naming
// the bad flag.
caricature::CaricatureOptions ResolveCaricatureOptions(const CaricatureFlags& flags);

// The eigenspace of --space (loaded into *storage), or the shipped one. Throws expcap::Error (one
// line, naming the file) for a file that cannot be read.
const caricature::Eigenspace& ResolveEigenspace(const CaricatureFlags& flags, caricature::Eigenspace* storage);

// The one face of `input` (a .pts, an image, a track CSV/JSON at `frame` or its first successful
// frame, a landmarks CSV of one row). Throws unless there is exactly one face.
FaceInput ReadOneFace(const std::string& input, std::optional<int64_t> frame);



struct MadeCaricature {
  caricature::Caricature caricature;
  landmarks::Shape in_image;                  // the caricature, the input's image pixels
  std::optional<viz::MaskLayer> hair_in_image;  // the hair warped onto it, when a photo was given
};

// The hair of `photo_bgr` (the image `face_in_image`'s points are on), extracted there
// (caricature/hair.h) and warped onto the caricature `caricature_in_image` (same pixels).
viz::MaskLayer HairOnCaricature(const cv::Mat& photo_bgr, const landmarks::Shape& face_in_image,
                                const landmarks::Shape& caricature_in_image);

// The flags resolved once: their eigenspace (--space, or the shipped one) and options; what every
// command that makes a caricature (caricature, animate, caricature-video, speak) builds on.
class CaricatureMaker {
 public:
  // Throws expcap::Error naming the bad flag or the unreadable --space file.
  explicit CaricatureMaker(const CaricatureFlags& flags);
  CaricatureMaker(const CaricatureMaker&) = delete;  // space_ may point into loaded_
  CaricatureMaker& operator=(const CaricatureMaker&) = delete;
  // The caricature of `face_in_image`; with a non-empty `photo_bgr` (the image the points are
  // on) also its hair, extracted there and warped onto the caricature.
  MadeCaricature Make(const landmarks::Shape& face_in_image, const cv::Mat& photo_bgr = {}) const;
  const caricature::Eigenspace& space() const { return *space_; }
  const caricature::CaricatureOptions& options() const { return options_; }

 private:
  caricature::Eigenspace loaded_;
  const caricature::Eigenspace* space_;
  caricature::CaricatureOptions options_;
};

}  // namespace expcap::cli
