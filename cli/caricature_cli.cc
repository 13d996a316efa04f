#include "caricature_cli.h"

#include "expcap/caricature/hair.h"

namespace expcap::cli {

void AddCaricatureOptions(CLI::App& cmd, std::string& space, CaricatureCliOptions& args) {
  cmd.add_option("--space", space, "Eigenspace file (default: the shipped one, 811 LFPW faces)");
  cmd.add_option("--shape", args.options.shape,
                 "Shape exaggeration K of every part (1: the face itself)")
      ->capture_default_str();
  cmd.add_option("--arrangement", args.options.arrangement,
                 "Arrangement exaggeration K (1: the parts where they are)")
      ->capture_default_str();
}

CaricatureMaker::CaricatureMaker(const std::string& space, const CaricatureCliOptions& args)
    : options_(args.options) {
  options_.Check();
  if (space.empty()) {
    space_ = &caricature::DefaultEigenspace();
  } else {
    loaded_ = caricature::LoadEigenspace(space);
    space_ = &*loaded_;
  }
}

MadeCaricature CaricatureMaker::Make(const landmarks::Shape& face_in_image,
                                     const cv::Mat& photo_bgr) const {
  MadeCaricature out;
  out.caricature = caricature::MakeCaricature(face_in_image, *space_, options_);
  out.in_image = out.caricature.in_image;
  if (!photo_bgr.empty()) {
    const caricature::HairLayer hair = caricature::ExtractHair(photo_bgr, face_in_image);
    out.hair_in_image = caricature::WarpHair(hair, face_in_image, out.in_image);
  }
  return out;
}

}  // namespace expcap::cli
