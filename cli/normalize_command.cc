// expcap normalize TRACK -o MOTION.json: a track (image pixels) becomes normalised motion, the
// per-frame displacement of every point from the neutral face in the canonical frame (paper 6.2
// step 1; frame definition in normalize/canonical.h).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_util.h"
#include "commands.h"
#include "expcap/base/sha256.h"
#include "expcap/base/error.h"
#include "expcap/landmarks/formats.h"
#include "expcap/normalize/motion.h"
#include "progress_bar.h"

namespace expcap::cli {
namespace {

struct NormalizeArgs {
  std::string track;
  std::string output;
  std::string method = "triangle";
  std::string neutral = "first";
  bool interpolate = false;
  double max_gap_s = 0.5;
  std::vector<int> stable_points;
  double huber_scale = 0.02;
  double window_s = 0.5;
};

normalize::MotionOptions ToOptions(const NormalizeArgs& args) {
  normalize::MotionOptions o;
  const auto method = normalize::MethodFromName(args.method);
  Require(method.has_value(), "--method: unknown method '" + args.method +
                                  "' (triangle, similarity, robust-similarity, affine)");
  o.normalize.method = *method;
  if (!args.stable_points.empty()) o.normalize.stable_points = args.stable_points;
  o.normalize.huber_scale = args.huber_scale;
  ParseNeutralOption(args.neutral, &o.neutral);
  o.neutral.window_s = args.window_s;
  o.interpolate_invalid = args.interpolate;
  o.max_gap_s = args.max_gap_s;
  o.Check();
  return o;
}

void RunNormalize(const NormalizeArgs& args, const GlobalFlags& flags) {
  const normalize::MotionOptions options = ToOptions(args);
  RequireExtension(args.output, {".json"}, "--output", "a .json motion file");
  RequireNotAnInput(args.output, args.track, "--output", "track");
  RequireOutputFolder(args.output, "--output");
  const landmarks::ShapeSequence track = landmarks::ReadAnyPoints(args.track);
  normalize::Motion motion;
  {
    ProgressBar bar("normalize", flags.quiet);
    motion = normalize::ComputeMotion(track, options, bar.AsCallback());
    bar.Finish();
  }
  motion.source_track = args.track;
  motion.source_track_sha256 = Sha256FileHex(args.track);
  motion.generator = "expcap " EXPCAP_VERSION " normalize";
  normalize::WriteMotionJson(motion, args.output);

  int valid = 0, interpolated = 0;
  for (const auto& f : motion.frames) {
    valid += f.valid;
    interpolated += f.interpolated;
  }
  const auto& neutral = motion.frames[static_cast<size_t>(motion.neutral_index)];
  std::printf("%s: %d frames, %d valid (%d interpolated), method %s, neutral frame %lld (%s, "
              "t=%.3f s)\n",
              args.output.c_str(), motion.num_frames(), valid, interpolated,
              std::string(normalize::MethodName(motion.method)).c_str(),
              static_cast<long long>(neutral.frame_index),
              std::string(normalize::NeutralRuleName(motion.neutral_rule)).c_str(),
              neutral.timestamp_s);
}

}  // namespace

void RegisterNormalize(CLI::App& app, const GlobalFlags& flags) {
  auto args = std::make_shared<NormalizeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "normalize",
      "Normalise a track into motion: displacement of every point from the neutral face in the "
      "canonical frame of the eye-corner/nose-bottom triangle (paper 6.2 step 1)");
  cmd->add_option("track", args->track, "Track file (.csv, .json or .pts), image pixels")
      ->required();
  cmd->add_option("-o,--output", args->output, "Motion file to write (.json)")->required();
  cmd->add_option("--method", args->method,
                  "triangle (default: each frame's own triangle, the paper's), similarity "
                  "(least squares over stable points), robust-similarity (Huber), affine "
                  "(exact 3-point affine)")
      ->capture_default_str();
  cmd->add_option("--neutral", args->neutral,
                  "Neutral face: 'first' tracked frame, a frame number, or 'auto' (the calmest "
                  "stretch)")
      ->capture_default_str();
  cmd->add_option("--neutral-window", args->window_s,
                  "auto neutral: length of the calm window, seconds")
      ->capture_default_str();
  cmd->add_flag("--interpolate", args->interpolate,
                "Fill short runs of untracked frames by linear interpolation");
  cmd->add_option("--max-gap", args->max_gap_s, "--interpolate: longest gap filled, seconds")
      ->capture_default_str();
  cmd->add_option("--stable-points", args->stable_points,
                  "similarity methods: point indices treated as rigid (default: eye corners "
                  "and nose)")
      ->delimiter(',');
  cmd->add_option("--huber", args->huber_scale,
                  "robust-similarity: Huber loss scale, canonical units")
      ->capture_default_str();
  cmd->callback([args, &flags] { RunNormalize(*args, flags); });
}

}  // namespace expcap::cli
