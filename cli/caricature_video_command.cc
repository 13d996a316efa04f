// expcap caricature-video VIDEO -o OUT.mp4 [--init FILE] [--csv POINTS.csv] [--shape K]
// [--arrangement K] [--head-motion G] [--gain G]: the whole chain for a user with one recording
// (paper 6.1 -> 6.3): track the 59 points, take the neutral frame (--neutral, as normalize),
// make the caricature of that face with its hair, play the person's own motion on it scaled to
// the exaggeration, and render it beside the input video.
#include <algorithm>
#include <cstdio>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include "caricature_cli.h"
#include "cli_util.h"
#include "commands.h"
#include "expcap/animation/animate.h"
#include "expcap/animation/frame_output.h"
#include "expcap/animation/render.h"
#include "expcap/base/error.h"
#include "expcap/capture/image_folder_source.h"
#include "expcap/capture/letterbox.h"
#include "expcap/landmarks/formats.h"
#include "expcap/normalize/motion.h"
#include "expcap/tracking/face_detector.h"
#include "expcap/tracking/track_video.h"
#include "progress_bar.h"

namespace expcap::cli {
namespace {

struct CaricatureVideoArgs {
  std::string video, output, init = "auto", csv;
  // The recording's neutral face (the caricature is made of it, the motion is measured from it).
  // 'first' by default, as `expcap normalize`: a recording normally starts neutral, and 'auto'
  // (the calmest stretch nearest the median shape) takes a held smile for the neutral face in a
  // clip that is mostly smiling (lp_d0: frame 49 of 78, mid-smile).
  std::string neutral = "first";
  CaricatureFlags caricature;
  double gain = 1.0;
  double head_motion = 1.0;
  bool no_head_scale = false;
};

// Tracks the whole video with the block tracker's defaults (as `expcap track` does), the dlib
// detector loaded only when it is needed.
landmarks::ShapeSequence TrackWholeVideo(const std::string& video, const std::string& init,
                                         const capture::VideoReaderOptions& reading, ProgressFn progress) {
  auto source = capture::OpenFrameSource(video, reading);
  std::unique_ptr<tracking::FaceLandmarkDetector> detector;
  const auto get_detector = [&]() -> tracking::FaceLandmarkDetector& {
    if (!detector) detector = std::make_unique<tracking::FaceLandmarkDetector>();
    return *detector;
  };
  std::optional<landmarks::Shape> first;
  if (init != "auto") first = landmarks::ReadFirstShape(init);
  const tracking::Redetector redetect = [&](const cv::Mat& bgr,
                                            const std::optional<landmarks::Shape>& last) {
    return tracking::Redetect(get_detector(), bgr, last);
  };
  const tracking::Refitter refit = [&](const cv::Mat& bgr, const cv::Rect& box)
      -> std::optional<landmarks::Shape> {
    return get_detector().Refit(bgr, box).shape_in_image;
  };
  landmarks::ShapeSequence track =
      tracking::TrackVideo(*source, first, redetect, {}, {}, progress, nullptr, refit);
  track.meta.source = video;
  return track;
}

// One pass over the video: frame `keep` (8-bit BGR), and the picture area inside the black bars
// common to the frames `sampled` (capture::PictureArea per frame; a bar common to all is as wide
// as the narrowest, so the common picture is the bounding box of the frames' own). Only the kept
// frame is held, so a huge frame size costs one frame of memory.
struct ReadBack {
  cv::Mat frame;
  cv::Rect picture;
};
ReadBack ReadFrameAndPicture(const std::string& video, int64_t keep, const std::set<int64_t>& sampled,
                             const capture::VideoReaderOptions& reading) {
  auto source = capture::OpenFrameSource(video, reading);
  capture::Frame frame;
  ReadBack out;
  size_t seen = 0;
  bool kept = false, any = false;
  while ((!kept || seen < sampled.size()) && source->Read(&frame)) {
    if (frame.index == keep) {
      out.frame = frame.bgr.clone();
      kept = true;
    }
    if (sampled.count(frame.index)) {
      ++seen;
      const cv::Rect area = capture::PictureArea(frame.bgr);
      out.picture = any ? (out.picture | area) : area;
      any = true;
    }
  }
  if (!kept) throw Error(video + ": frame " + std::to_string(keep) + " cannot be read again");
  if (!any) out.picture = cv::Rect(0, 0, out.frame.cols, out.frame.rows);
  return out;
}

void RunCaricatureVideo(const CaricatureVideoArgs& a, const GlobalFlags& flags) {
  // Every output checked before anything is read or written.
  RequireExtension(a.output, {".mp4", ".mkv", ".avi", ".mov", ".gif"}, "--output",
                   "a video (.mp4, .gif, .mkv, .avi, .mov)");
  RequireOutputFolder(a.output, "--output");
  RequireNotAnInput(a.output, a.video, "--output", "video");
  if (a.init != "auto") RequireNotAnInput(a.output, a.init, "--output", "--init points file");
  if (!a.csv.empty()) {
    RequireExtension(a.csv, {".csv"}, "--csv", "a .csv track");
    RequireOutputFolder(a.csv, "--csv");
    RequireNotAnInput(a.csv, a.video, "--csv", "video");
    RequireNotAnInput(a.csv, a.output, "--csv", "--output video");
    if (a.init != "auto") RequireNotAnInput(a.csv, a.init, "--csv", "--init points file");
  }
  animation::AnimateOptions ao;
  ao.scaling.gain = a.gain;
  ao.head_motion = a.head_motion;
  ao.head_scale = !a.no_head_scale;
  ao.Check();
  {
    normalize::NeutralOptions check;
    ParseNeutralOption(a.neutral, &check);  // refused before the (long) tracking
  }
  const CaricatureMaker maker(a.caricature);
  // As `expcap track`: frames upright (autorotation), --threads for decoding.
  capture::VideoReaderOptions reading;
  reading.threads = flags.threads;

  // 1. Track (6.1).
  landmarks::ShapeSequence track;
  {
    ProgressBar bar("track", flags.quiet);
    track = TrackWholeVideo(a.video, a.init, reading, bar.AsCallback());
  }
  // 2. The neutral frame and the person's own motion (6.2 step 1).
  normalize::MotionOptions mo;
  ParseNeutralOption(a.neutral, &mo.neutral);
  mo.interpolate_invalid = true;
  const normalize::Motion motion = normalize::ComputeMotion(track, mo);
  const landmarks::FrameRecord& neutral = track.frames[static_cast<size_t>(motion.neutral_index)];
  // 3. The caricature of that face, its hair from that frame.
  // The neutral frame, and frames spread over the recording to find black bars encoded into the
  // picture (lp_d0 has 27 rows at the bottom): the input is shown without them.
  std::set<int64_t> sampled;
  for (size_t q = 0; q <= 4; ++q) sampled.insert(track.frames[(track.frames.size() - 1) * q / 4].frame_index);
  const ReadBack read_back = ReadFrameAndPicture(a.video, neutral.frame_index, sampled, reading);
  const cv::Rect picture = read_back.picture;
  const cv::Mat& neutral_bgr = read_back.frame;
  const MadeCaricature car = maker.Make(neutral.shape, neutral_bgr);
  // 4. Their own motion on it, scaled to the exaggeration (6.3), with their head motion.
  const averaging::Expression own = animation::ExpressionFromMotion(motion, "own");
  const animation::HeadMotion head = animation::HeadMotionFromTrack(track, motion.neutral_index);
  animation::Animation anim;
  {
    ProgressBar bar("animate", flags.quiet);
    anim = animation::Animate(own, neutral.shape, car.in_image, ao, &head, bar.AsCallback());
  }
  // 5. Rendered beside the input (each drawing frame as tall as the video).
  viz::FaceDrawingOptions drawing;
  drawing.height_px = 2 * (std::max(track.meta.height, 128) / 2);
  drawing.width_px = drawing.height_px;
  const animation::AnimationRenderer renderer(anim, drawing, car.hair_in_image);
  auto source = capture::OpenFrameSource(a.video, reading);
  capture::Frame frame;
  cv::Mat last;
  {
    ProgressBar bar("render", flags.quiet);
    animation::WriteFrames(
        [&](int k) {
          // Frames are asked for in order; a video shorter on the second read repeats its last.
          if (source->Read(&frame)) {
            // A damaged video may change its frame size: the bars apply where they fit.
            const cv::Rect fit = picture & cv::Rect(0, 0, frame.bgr.cols, frame.bgr.rows);
            last = fit.area() > 0 ? frame.bgr(fit) : frame.bgr;
          }
          return renderer.Render(k, last);
        },
        renderer.num_frames(), anim.fps > 0 ? anim.fps : 25.0, a.output, bar.AsCallback());
  }
  if (!a.csv.empty()) {
    landmarks::WriteTrackCsv(anim.ToSequence(a.video, "expcap " EXPCAP_VERSION " caricature-video"),
                             a.csv);
  }
  std::printf("caricature-video: %zu frames, neutral frame %lld, %s -> %s\n", anim.frames.size(),
              static_cast<long long>(neutral.frame_index), anim.adjustments.Describe(static_cast<int>(anim.frames.size())).c_str(),
              a.output.c_str());
}

}  // namespace

void RegisterCaricatureVideo(CLI::App& app, const GlobalFlags& flags) {
  auto args = std::make_shared<CaricatureVideoArgs>();
  CLI::App* cmd = app.add_subcommand(
      "caricature-video",
      "One recording in, its caricature moving with the person's own expressions out, beside "
      "the input (track, neutral frame, caricature with hair, motion scaled to it: paper 6.3)");
  cmd->add_option("video", args->video, "Video file")->required();
  cmd->add_option("-o,--output", args->output, "Output video (.mp4, .gif, ...)")->required();
  cmd->add_option("--init", args->init,
                  "First-frame points: 'auto' (dlib) or a points file (.json, .csv, .pts)")
      ->capture_default_str();
  cmd->add_option("--csv", args->csv, "Also write the animated 59 points (track CSV)");
  cmd->add_option("--neutral", args->neutral,
                  "Neutral face: 'first' tracked frame, a frame number, or 'auto' (the calmest stretch)")
      ->capture_default_str();
  AddCaricatureFlags(cmd, &args->caricature);
  cmd->add_option("--gain", args->gain, "Gain on the expression motion (1: as recorded)")
      ->capture_default_str();
  cmd->add_option("--head-motion", args->head_motion,
                  "Gain on the recorded head translation, roll and scale (0: still head)")
      ->capture_default_str();
  cmd->add_flag("--no-head-scale", args->no_head_scale,
                "Carry the head's translation and roll only, not its scale (distance to the camera)");
  cmd->callback([args, &flags] { RunCaricatureVideo(*args, flags); });
}

}  // namespace expcap::cli
