// expcap animate FACE [--space SPACE] [--shape K --arrangement K] (--db LIB --expression NAME
// [--person P] | --motion MOTION.json) [--extrapolate X] [--hair IMAGE] [--fps F] [--gain G]
// [--motion-rule part-size|uniform] [--head-motion G] -o OUT.mp4|OUT.gif|DIR/ [--csv POINTS.csv]
// [--sheet OUT.png [--sheet-frames 1,8,14,21]]: the caricature of FACE moving with an expression
// (paper 6.2 step 3, 6.3), each part's motion scaled to its exaggeration, every frame kept
// within the caricature constraints, drawn frame by frame.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "caricature_cli.h"
#include "cli_util.h"
#include "commands.h"
#include "expcap/animation/animate.h"
#include "expcap/animation/frame_output.h"
#include "expcap/animation/render.h"
#include "expcap/base/error.h"
#include "expcap/capture/image_folder_source.h"
#include "expcap/capture/image_io.h"
#include "expcap/landmarks/formats.h"
#include "expcap/library/library.h"
#include "expcap/normalize/motion.h"
#include "progress_bar.h"

namespace expcap::cli {
namespace {

struct AnimateArgs {
  std::string face, db, expression, person, motion, hair, output, csv, sheet;
  std::string rule = "part-size";
  std::vector<int> sheet_frames = {1, 8, 14, 21};
  CaricatureFlags caricature;
  double extrapolate = 0.0, fps = 0.0, gain = 1.0, head_motion = 0.0;
  bool no_head_scale = false;
  int frames = 0, size = 512;
  int64_t frame = -1;  // --frame: the frame of a track FACE; -1: its first successful one
};

// The expression from the library (an average, or the person's latest entry) or a motion file.
averaging::Expression LoadExpression(const AnimateArgs& a, std::optional<normalize::Motion>* motion) {
  if (!a.motion.empty()) {
    *motion = normalize::ReadMotionJson(a.motion);
    return animation::ExpressionFromMotion(
        **motion, "own motion " + std::filesystem::path(a.motion).filename().string());
  }
  library::LibraryOptions lo;
  lo.create_if_missing = false;
  library::Library lib(a.db, lo);
  if (!a.person.empty()) {
    const auto entries = lib.Find(a.expression, a.person);
    Require(!entries.empty(), a.db + ": person '" + a.person + "' has no '" + a.expression +
                                  "' entry (see `expcap library list`)");
    return entries.back().AsExpression();
  }
  const auto average = lib.GetAverage(a.expression);
  Require(average.has_value(), a.db + ": no average of '" + a.expression +
                                   "' (build it with `expcap library average --expression " +
                                   a.expression + "`, or give --person)");
  return average->expression;
}

void RunAnimate(const AnimateArgs& a, const GlobalFlags& flags) {
  Require(a.motion.empty() != a.db.empty(), "give either --db with --expression, or --motion");
  Require(a.db.empty() || !a.expression.empty(), "--db needs --expression NAME");
  Require(a.head_motion == 0 || !a.motion.empty(),
          "--head-motion needs --motion (a library expression has no head motion)");
  const auto rule = animation::MotionRuleFromName(a.rule);
  Require(rule.has_value(), "--motion-rule: unknown rule '" + a.rule + "' (part-size, uniform)");
  animation::AnimateOptions ao;
  ao.scaling.rule = *rule;
  ao.scaling.gain = a.gain;
  ao.extrapolation = a.extrapolate;
  ao.num_frames = a.frames;
  ao.fps = a.fps;
  ao.min_fps = 25;  // a video: an average's 13 fps would be choppy
  ao.head_motion = a.head_motion;
  ao.head_scale = !a.no_head_scale;
  ao.Check();
  // Every output checked before anything is read or written.
  const std::vector<std::pair<std::string, std::string>> inputs = {
      {a.face, "FACE"}, {a.caricature.space, "--space"}, {a.db, "--db"}, {a.motion, "--motion"}, {a.hair, "--hair"}};
  auto check_output = [&](const std::string& path, const std::string& option) {
    for (const auto& [input, what] : inputs) {
      if (!input.empty()) RequireNotAnInput(path, input, option, what);
    }
  };
  // A video or a folder, else a clear error.
  if (animation::FrameOutputKindOf(a.output) == animation::FrameOutputKind::kVideo) {
    RequireOutputFolder(a.output, "--output");
  }
  check_output(a.output, "--output");
  if (!a.csv.empty()) {
    RequireExtension(a.csv, {".csv"}, "--csv", "a .csv track");
    RequireOutputFolder(a.csv, "--csv");
    check_output(a.csv, "--csv");
    RequireNotAnInput(a.csv, a.output, "--csv", "--output");
  }
  if (!a.sheet.empty()) {
    RequireExtension(a.sheet, {".png", ".svg", ".pdf"}, "--sheet", "a .png, .svg or .pdf sheet");
    RequireOutputFolder(a.sheet, "--sheet");
    check_output(a.sheet, "--sheet");
    RequireNotAnInput(a.sheet, a.output, "--sheet", "--output");
    for (int f : a.sheet_frames) Require(f >= 1, "--sheet-frames: frames count from 1");
  }
  Require(a.size >= 64 && a.size <= 4096, "--size must be in [64, 4096]");

  const CaricatureMaker maker(a.caricature);
  const landmarks::Shape face =
      ReadOneFace(a.face, a.frame >= 0 ? std::optional<int64_t>(a.frame) : std::nullopt).shape_in_image;
  const cv::Mat photo = a.hair.empty() ? cv::Mat() : ReadPhotoOrFirstFrame(a.hair, "--hair");
  const MadeCaricature car = maker.Make(face, photo);
  std::optional<normalize::Motion> motion;
  const averaging::Expression expression = LoadExpression(a, &motion);
  std::optional<animation::HeadMotion> head;
  if (motion && a.head_motion > 0) head = animation::HeadMotionFromMotion(*motion);

  animation::Animation anim;
  {
    ProgressBar bar("animate", flags.quiet);
    anim = animation::Animate(expression, face, car.in_image, ao, head ? &*head : nullptr,
                              bar.AsCallback());
  }
  viz::FaceDrawingOptions drawing;
  drawing.width_px = drawing.height_px = a.size;
  const animation::AnimationRenderer renderer(anim, drawing, car.hair_in_image);
  {
    ProgressBar bar("render", flags.quiet);
    animation::WriteFrames([&](int k) { return renderer.Render(k); }, renderer.num_frames(),
                           anim.fps, a.output, bar.AsCallback());
  }
  if (!a.sheet.empty()) {
    std::vector<cv::Mat> cells;
    std::vector<std::string> labels;
    // Sheet frames count the expression's own frames (an average's 21), shown at their time in
    // the output, which may have been resampled to another rate.
    for (int f : a.sheet_frames) {
      const int own = std::min(f, anim.own_frames) - 1;
      const int k = anim.OutputFrameOf(own);
      cells.push_back(renderer.Render(k));
      char label[64];
      std::snprintf(label, sizeof(label), "frame %d (%.2f s)", own + 1, k / anim.fps);
      labels.push_back(label);
    }
    viz::ContactSheetOptions so;
    so.title = expression.name + " on the caricature of " +
               std::filesystem::path(a.face).filename().string();
    viz::WriteContactSheet(cells, labels, a.sheet, so);
  }
  if (!a.csv.empty()) {
    landmarks::WriteTrackCsv(anim.ToSequence(a.face, "expcap " EXPCAP_VERSION " animate"), a.csv);
  }
  std::printf("animated '%s' on the caricature of %s: %zu frames at %.3g fps, %s -> %s\n",
              expression.name.c_str(), a.face.c_str(), anim.frames.size(), anim.fps,
              anim.adjustments.Describe(static_cast<int>(anim.frames.size())).c_str(), a.output.c_str());
}

}  // namespace

void RegisterAnimate(CLI::App& app, const GlobalFlags& flags) {
  auto args = std::make_shared<AnimateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "animate", "The caricature of a face moving with an expression, each part's motion scaled "
                 "to its exaggeration (paper 6.3); video, GIF or PNG frames");
  cmd->add_option("face", args->face,
                  "The face: points file (.pts), track (.csv, .json; --frame), landmarks CSV row or image")
      ->required();
  AddCaricatureFlags(cmd, &args->caricature);
  cmd->add_option("--db", args->db, "Expression library (SQLite)");
  cmd->add_option("--expression", args->expression, "Expression name in the library");
  cmd->add_option("--person", args->person, "That person's own expression, not the average");
  cmd->add_option("--motion", args->motion, "A motion file (expcap normalize) instead of the library");
  cmd->add_option("--extrapolate", args->extrapolate,
                  "Linear extrapolation past the apex, times the onset-to-apex duration (6.3)")
      ->capture_default_str();
  cmd->add_option("--gain", args->gain, "Gain on the expression motion (1: as recorded)")
      ->capture_default_str();
  cmd->add_option("--motion-rule", args->rule,
                  "Motion scaling: part-size (each part's motion times its exaggeration) or uniform")
      ->capture_default_str();
  cmd->add_option("--head-motion", args->head_motion,
                  "With --motion: gain on the recorded head translation, roll and scale (0: still)")
      ->capture_default_str();
  cmd->add_flag("--no-head-scale", args->no_head_scale,
                "Carry the head's translation and roll only, not its scale (distance to the camera)");
  cmd->add_option("--hair", args->hair,
                  "The photograph FACE's points are on (or a video: its first frame): hair from it");
  cmd->add_option("--fps", args->fps,
                  "Frame rate, resampled keeping the duration (0: the expression's own, at least 25)")
      ->capture_default_str();
  cmd->add_option("--frame", args->frame,
                  "Frame of a track FACE to take the face from (e.g. the motion's neutral frame; "
                  "default: the first successful)");
  cmd->add_option("--frames", args->frames, "Frames (0: the expression's own)")->capture_default_str();
  cmd->add_option("--size", args->size, "Drawing size in pixels (square)")->capture_default_str();
  cmd->add_option("-o,--output", args->output, "OUT.mp4, OUT.gif or a folder DIR/ of PNG frames")
      ->required();
  cmd->add_option("--csv", args->csv, "Also write the animated 59 points (track CSV)");
  cmd->add_option("--sheet", args->sheet, "Also write a contact sheet (.png, .svg, .pdf)");
  cmd->add_option("--sheet-frames", args->sheet_frames,
                  "Frames of the expression on the sheet, from 1 (shown at their time in the output)")
      ->delimiter(',')
      ->capture_default_str();
  cmd->callback([args, &flags] { RunAnimate(*args, flags); });
}

}  // namespace expcap::cli
