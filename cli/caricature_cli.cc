#include "caricature_cli.h"

#include "expcap/caricature/hair.h"

namespace expcap::cli {

CaricatureMaker::CaricatureMaker(const CaricatureFlags& flags)
    : space_(&ResolveEigenspace(flags, &loaded_)), options_(ResolveCaricatureOptions(flags)) {}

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
