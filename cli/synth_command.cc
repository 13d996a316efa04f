// expcap synth -o OUTDIR: synthetic face videos with exact 59-point ground truth, one clip per
// person and expression, plus OUTDIR/manifest.json listing them (samples/synthetic.h).
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/landmarks/formats.h"
#include "expcap/samples/synthetic.h"
#include "expcap/tracking/face_detector.h"
#include "progress_bar.h"

namespace expcap::cli {
namespace {

struct SynthArgs {
  std::string output;
  int people = 3;
  std::string expressions = "happiness,anger,fear,surprise,neutral";
  int width = 640, height = 480, frames = 75;
  double fps = 25.0;
  uint64_t seed = 1;
  double head_motion = 1.0;
  double noise = 2.0;
  double lighting = 0.3;
  double iod = 100.0;
  int crf = 18;
  bool no_relax = false;
  double yaw = 0, blink_every = 0, talk = 0, motion_blur = 0;
  std::vector<std::string> photos, photo_points;
};

// The people of --photo: each photo with its points (--photo-points, in the same order), or
// dlib's detection of the largest face in it.
std::vector<samples::Person> PhotoPeople(const SynthArgs& args) {
  Require(args.photo_points.empty() || args.photo_points.size() == args.photos.size(),
          "synth: " + std::to_string(args.photo_points.size()) + " --photo-points for " +
              std::to_string(args.photos.size()) + " --photo (give one for each, or none)");
  std::vector<samples::Person> people;
  std::unique_ptr<tracking::FaceLandmarkDetector> detector;  // loaded when first needed
  for (size_t i = 0; i < args.photos.size(); ++i) {
    const std::string& file = args.photos[i];
    const cv::Mat bgr = ReadPhotoOrFirstFrame(file, "synth: --photo");
    landmarks::Shape points;
    if (!args.photo_points.empty()) {
      points = landmarks::ReadFirstShape(args.photo_points[i]);
    } else {
      if (!detector) detector = std::make_unique<tracking::FaceLandmarkDetector>();
      const auto found = detector->DetectLargest(bgr);
      Require(found.has_value(), "synth: --photo: no face found in '" + file + "'");
      points = found->shape_in_image;
    }
    try {
      people.push_back(samples::MakePhotoPerson(static_cast<int>(i), args.seed, bgr, points, 100.0,
                                                file));
    } catch (const Error& e) {
      throw Error("synth: --photo '" + file + "': " + e.what());
    }
  }
  return people;
}

std::vector<samples::Expression> ParseExpressions(const std::string& list) {
  std::vector<samples::Expression> out;
  std::stringstream in(list);
  std::string name;
  while (std::getline(in, name, ',')) {
    name.erase(0, name.find_first_not_of(" \t"));
    name.erase(name.find_last_not_of(" \t") + 1);
    if (name.empty()) continue;
    name = Lower(name);
    const auto e = samples::ExpressionFromName(name);
    Require(e.has_value(), "synth: --expressions: unknown expression '" + name +
                               "' (known: happiness, anger, fear, surprise, neutral)");
    if (std::find(out.begin(), out.end(), *e) == out.end()) out.push_back(*e);
  }
  Require(!out.empty(), "synth: --expressions: no expression given");
  return out;
}

void RunSynth(const SynthArgs& args, const GlobalFlags& flags) {
  Require(args.people >= 1 && args.people <= 200,
          "synth: --people must be in [1, 200], got " + std::to_string(args.people));
  Require(args.head_motion >= 0 && args.head_motion <= 5,
          "synth: --head-motion must be in [0, 5], got " + std::to_string(args.head_motion));
  const std::vector<samples::Expression> expressions = ParseExpressions(args.expressions);
  const std::vector<samples::Person> photo_people = PhotoPeople(args);
  const int people = photo_people.empty() ? args.people : static_cast<int>(photo_people.size());

  // The head motion at scale 1: +-10 px (at 100 px IOD) translation, +-4 degrees, +-3 % scale.
  samples::ClipOptions base;
  base.width = args.width;
  base.height = args.height;
  base.frames = args.frames;
  base.fps = args.fps;
  base.iod_px = args.iod;
  base.head.translation_px = 10.0 * args.head_motion * args.iod / 100.0;
  base.head.rotation_deg = 4.0 * args.head_motion;
  base.head.scale = 0.03 * args.head_motion;
  base.lighting_drift = args.lighting;
  base.noise_sigma = args.noise;
  base.relax = !args.no_relax;
  base.yaw_deg = args.yaw;
  base.blink_every_s = args.blink_every;
  base.talk = args.talk;
  base.motion_blur = args.motion_blur;
  base.crf = args.crf;
  base.seed = args.seed;
  base.Check();  // before anything is written

  const std::filesystem::path dir(args.output);
  CreateOutputFolder(dir, "synth: --output");

  nlohmann::ordered_json manifest;
  manifest["format"] = "expcap-synth-manifest";
  manifest["version"] = 1;
  manifest["generator"] = "expcap synth";
  manifest["settings"] = {{"people", people},       {"width", args.width},
                          {"height", args.height},       {"frames", args.frames},
                          {"fps", args.fps},             {"seed", args.seed},
                          {"head_motion", args.head_motion}, {"noise", args.noise},
                          {"lighting", args.lighting},   {"iod", args.iod},
                          {"crf", args.crf},             {"relax", !args.no_relax}};
  manifest["people"] = nlohmann::ordered_json::array();
  manifest["clips"] = nlohmann::ordered_json::array();

  ProgressBar bar("synth", flags.quiet);
  const ProgressFn progress = bar.AsCallback();
  const int64_t total = static_cast<int64_t>(people) *
                        static_cast<int64_t>(expressions.size()) * args.frames;
  int64_t done = 0;
  for (int id = 0; id < people; ++id) {
    const samples::Person person = photo_people.empty() ? samples::MakePerson(id, args.seed)
                                                        : photo_people[static_cast<size_t>(id)];
    manifest["people"].push_back({{"id", id},
                                  {"seed", args.seed},
                                  {"iod_px", person.neutral_in_face.InterOcularDistance()},
                                  {"expression_gain", person.expression_gain},
                                  {"onset_delay_s", person.onset_delay_s},
                                  {"speed", person.speed}});
    if (!person.photo_name.empty()) manifest["people"].back()["photo"] = person.photo_name;
    for (const samples::Expression e : expressions) {
      samples::ClipOptions options = base;
      options.expression = e;
      // Each clip its own head motion and noise, reproducible from --seed.
      options.seed = args.seed * 1000003ULL + static_cast<uint64_t>(id) * 101ULL +
                     static_cast<uint64_t>(e);
      char name[64];
      std::snprintf(name, sizeof(name), "p%02d_%s", id,
                    std::string(samples::ExpressionName(e)).c_str());
      const int64_t before = done;
      const samples::WrittenClip clip = samples::WriteClip(
          person, options, dir, name,
          [&](int64_t k, int64_t) { ReportProgress(progress, before + k, total); });
      done = before + args.frames;
      int apex = 0;
      double best = -1;
      for (int k = 0; k < options.frames; ++k) {
        const double a = samples::IntensityAt(person, options, k / options.fps);
        if (a > best) best = a, apex = k;
      }
      manifest["clips"].push_back({{"person", id},
                                   {"expression", std::string(samples::ExpressionName(e))},
                                   {"video", clip.video.filename().string()},
                                   {"truth_csv", clip.truth_csv.filename().string()},
                                   {"truth_json", clip.truth_json.filename().string()},
                                   {"frames", clip.frames},
                                   {"apex_frame", apex},
                                   {"seed", options.seed}});
    }
  }
  bar.Finish();
  WriteFileAtomically(dir / "manifest.json", manifest.dump(2) + "\n");
  if (!flags.quiet) {
    std::fprintf(stderr, "synth: %zu clips in %s (manifest.json)\n", manifest["clips"].size(),
                 dir.string().c_str());
  }
}

}  // namespace

void RegisterSynth(CLI::App& app, const GlobalFlags& flags) {
  auto args = std::make_shared<SynthArgs>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "Generate synthetic face videos with exact 59-point ground truth");
  cmd->add_option("-o,--output", args->output, "Output folder (created if missing)")->required();
  CLI::Option* people =
      cmd->add_option("--people", args->people, "Number of different people")->capture_default_str();
  cmd->add_option("--expressions", args->expressions,
                  "Comma-separated: happiness,anger,fear,surprise,neutral")
      ->capture_default_str();
  cmd->add_option("--width", args->width, "Frame width in pixels (even)")->capture_default_str();
  cmd->add_option("--height", args->height, "Frame height in pixels (even)")->capture_default_str();
  cmd->add_option("--frames", args->frames, "Frames per clip")->capture_default_str();
  cmd->add_option("--fps", args->fps, "Frames per second")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed: same seed, identical clips")->capture_default_str();
  cmd->add_option("--head-motion", args->head_motion,
                  "Head motion scale (1: +-10 px, +-4 deg, +-3 % at 100 px IOD; 0: still)")
      ->capture_default_str();
  cmd->add_option("--noise", args->noise, "Sensor noise sigma in grey levels")->capture_default_str();
  cmd->add_option("--lighting", args->lighting, "Lighting drift 0..1")->capture_default_str();
  cmd->add_option("--iod", args->iod, "Inter-ocular distance of the mean face in pixels")
      ->capture_default_str();
  cmd->add_option("--crf", args->crf, "H.264 constant rate factor (0 = lossless .. 51)")
      ->capture_default_str();
  cmd->add_flag("--no-relax", args->no_relax, "Hold the apex to the end instead of relaxing");
  cmd->add_option("--yaw", args->yaw, "Out-of-plane head turn amplitude in degrees (0..30)")
      ->capture_default_str();
  cmd->add_option("--blink-every", args->blink_every, "Blink every N seconds (0: no blinks)")
      ->capture_default_str();
  cmd->add_option("--talk", args->talk, "Talking: mouth opening amplitude in IOD (0..0.5)")
      ->capture_default_str();
  cmd->add_option("--motion-blur", args->motion_blur,
                  "Motion blur: exposure as a fraction of the frame interval (0..1)")
      ->capture_default_str();
  cmd->add_option("--photo", args->photos,
                  "A photograph (or a video's first frame) as a person's face (repeat for more people; one person a photo)")
      ->check(CLI::ExistingFile)
      ->excludes(people);
  cmd->add_option("--photo-points", args->photo_points,
                  "The 59 or 68 points of each --photo (.pts, .csv, .json; default: dlib's detection)")
      ->check(CLI::ExistingFile);
  cmd->callback([args, &flags] { RunSynth(*args, flags); });
}

}  // namespace expcap::cli
