#include "caricature_cli.h"

#include <cstdlib>
#include <map>

#include "cli_util.h"
#include "expcap/base/error.h"
#include "expcap/caricature/hair.h"
#include "expcap/landmarks/scheme.h"

namespace expcap::cli {
namespace {

namespace lm = expcap::landmarks;
namespace car = expcap::caricature;

std::map<lm::Part, double> ParseParts(const std::vector<std::string>& items) {
  std::map<lm::Part, double> out;
  for (const std::string& item : items) {
    const size_t eq = item.find('=');
    Require(eq != std::string::npos, "--part " + item + ": expected NAME=K, e.g. mouth=3");
    const std::string name = item.substr(0, eq);
    const auto part = lm::PartFromName(name);
    Require(part.has_value(), "--part " + item + ": unknown part '" + name +
                                  "' (jaw, brow_left, brow_right, nose, eye_left, eye_right, mouth)");
    char* end = nullptr;
    const std::string value = item.substr(eq + 1);
    const double k = std::strtod(value.c_str(), &end);
    Require(!value.empty() && end != nullptr && *end == '\0', "--part " + item + ": '" + value + "' is not a number");
    out[*part] = k;
  }
  return out;
}

}  // namespace

void AddCaricatureFlags(CLI::App* cmd, CaricatureFlags* f) {
  cmd->add_option("--space", f->space, "Eigenspace (.json; default: the shipped one, 811 LFPW faces)");
  cmd->add_option("--shape", f->options.shape, "Intensity of the part shapes (1 = the face itself)")
      ->capture_default_str();
  cmd->add_option("--arrangement", f->options.arrangement, "Intensity of the part arrangement")
      ->capture_default_str();
  cmd->add_option("--part", f->parts, "Shape intensity of one part, NAME=K (e.g. mouth=3); repeatable");
  cmd->add_option("--rule", f->rule,
                  "Ratio of score: sigma (coefficient in population standard deviations) or share "
                  "(share of the face's deviation)")
      ->capture_default_str();
  cmd->add_option("--threshold", f->options.sigma_threshold,
                  "sigma rule: components below this many standard deviations are left as they are")
      ->capture_default_str();
  cmd->add_option("--full", f->options.sigma_full,
                  "sigma rule: components from this many standard deviations on get the whole intensity")
      ->capture_default_str();
  cmd->add_flag("--zero-below-threshold", f->options.zero_below_threshold,
                "Set components below the threshold to the mean (the paper's literal k = 0)");
  cmd->add_flag("--no-adjust", f->no_adjust, "Skip the merge constraints (may draw a broken face)");
}

car::CaricatureOptions ResolveCaricatureOptions(const CaricatureFlags& f) {
  car::CaricatureOptions o = f.options;
  o.part_shape = ParseParts(f.parts);
  const auto rule = car::ScoreRuleFromName(f.rule);
  Require(rule.has_value(), "--rule " + f.rule + ": expected sigma or share");
  o.rule = *rule;
  o.adjust = !f.no_adjust;
  o.Check();
  return o;
}

const car::Eigenspace& ResolveEigenspace(const CaricatureFlags& f, car::Eigenspace* storage) {
  if (f.space.empty()) return car::DefaultEigenspace();
  try {
    *storage = car::LoadEigenspace(f.space);
  } catch (const Error& e) {
    throw Error("--space " + f.space + ": " + e.what());
  }
  return *storage;
}

FaceInput ReadOneFace(const std::string& input, std::optional<int64_t> frame) {
  FaceInputOptions o;
  o.frame = frame;
  const FaceInputs in = ReadFaceInputs({input}, o);
  Require(!in.faces.empty(), input + ": no face");
  Require(in.faces.size() == 1, input + ": " + std::to_string(in.faces.size()) +
                                    " faces; give one face (a .pts, an image, a track file with --frame)");
  return in.faces.front();
}

viz::MaskLayer HairOnCaricature(const cv::Mat& photo_bgr, const lm::Shape& face_in_image,
                                const lm::Shape& caricature_in_image) {
  const car::HairLayer hair = car::ExtractHair(photo_bgr, face_in_image);
  return car::WarpHair(hair, face_in_image, caricature_in_image);
}

CaricatureMaker::CaricatureMaker(const CaricatureFlags& flags)
    : space_(&ResolveEigenspace(flags, &loaded_)), options_(ResolveCaricatureOptions(flags)) {}

MadeCaricature CaricatureMaker::Make(const lm::Shape& face_in_image, const cv::Mat& photo_bgr) const {
  MadeCaricature out;
  out.caricature = car::MakeCaricature(face_in_image, *space_, options_);
  out.in_image = out.caricature.in_image;
  if (!photo_bgr.empty()) out.hair_in_image = HairOnCaricature(photo_bgr, face_in_image, out.in_image);
  return out;
}

}  // namespace expcap::cli
