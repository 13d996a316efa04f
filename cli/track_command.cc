// expcap track VIDEO --init auto|FILE -o TRACK.json [--csv TRACK.csv] [--overlay OUT.mp4]
//   [--tracker blockmatch|dlib] [--block N] [--search N] [--refit-every N] ...
// Tracks the 59 feature points through a video (paper 6.1): block matching in the frame
// stabilised on the inner eye corners, or the per-frame dlib baseline. Writes the track in
// original-image pixels with per-frame stabilising transforms and confidences (JSON), the
// point-scheme CSV, and an overlay video with the points and part contours on every frame.
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_util.h"
#include "commands.h"
#include "expcap/base/error.h"
#include "expcap/capture/image_folder_source.h"
#include "expcap/capture/prefetch_source.h"
#include "expcap/capture/video_writer.h"
#include "expcap/landmarks/formats.h"
#include "expcap/tracking/block_tracker.h"
#include "expcap/tracking/dlib_tracker.h"
#include "expcap/tracking/face_detector.h"
#include "expcap/tracking/track_video.h"
#include "expcap/viz/draw_shape.h"
#include "progress_bar.h"

namespace expcap::cli {
namespace {

struct TrackArgs {
  std::string video;
  std::string init = "auto";
  std::string output;
  std::string csv;
  std::string overlay;
  std::string tracker = "blockmatch";
  std::string model;
  bool no_autorotate = false;
  int dlib_detect_every = 0;
  std::string given_points;  // --given-points; empty: not given (features)
  tracking::TrackVideoOptions options;
};

// Draws one frame of the overlay: points and contours, or "face lost".
cv::Mat OverlayFrame(const cv::Mat& bgr, const landmarks::FrameRecord& r) {
  cv::Mat out = bgr.clone();
  if (r.success && r.shape.AllFinite()) {
    viz::DrawShape(out, r.shape);
  } else {
    cv::putText(out, "face lost", cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.6,
                cv::Scalar(0, 0, 255), 2);
  }
  return out;
}

std::string SettingsJson(const TrackArgs& a) {
  const auto& t = a.options.tracker;
  nlohmann::ordered_json j;
  j["tracker"] = a.tracker;
  j["init"] = a.init;
  j["autorotate"] = !a.no_autorotate;
  if (a.tracker == "blockmatch") {
    j["block"] = t.match.block;
    j["search"] = t.match.search;
    j["cost"] = std::string(tracking::MatchCostName(t.match.cost));
    j["strategy"] = std::string(tracking::SearchStrategyName(t.match.strategy));
    j["subpixel"] = std::string(tracking::SubpixelName(t.match.subpixel));
    j["reference_search"] = t.reference_search;
    j["stabilize_scale"] = t.stabilize_scale;
    j["mask_background"] = t.mask_background;
    j["anchor_radius"] = t.anchor_radius;
    j["anchor_min_ncc"] = t.anchor_min_ncc;
    j["segment_every"] = a.options.segment_every;
    j["redetect_every"] = a.options.redetect_every;
    j["refit_every"] = a.options.refit_every;
    if (a.init != "auto") j["given_points"] = a.given_points.empty() ? "features" : a.given_points;
    j["motion_noise"] = a.options.fusion.motion_noise_iod;
    j["fit_noise"] = a.options.fusion.fit_noise_iod;
    j["fit_noise_jaw"] = a.options.fusion.fit_noise_jaw_iod;
  }
  return j.dump();
}

// The matcher's cost, search strategy, sub-pixel method, re-anchoring thresholds, scale
// stabilisation, background mask, colour segmentation and reference search are not options of
// the command: no other setting of them beat the defaults on the annotated slice, the generated
// clips and the real clips together (issue 7: "options that no longer help are removed";
// tracking/README.md, "Settings that are not options"). They stay in BlockTrackerOptions for the
// benches and tests that compare them.
void CheckArgs(const TrackArgs& a) {
  Require(a.tracker == "blockmatch" || a.tracker == "dlib",
          "--tracker: unknown tracker '" + a.tracker + "' (blockmatch, dlib)");
  Require(a.given_points.empty() || a.given_points == "features" || a.given_points == "skin",
          "--given-points: unknown kind '" + a.given_points + "' (features, skin)");
  Require(a.given_points.empty() || a.init != "auto",
          "--given-points: only with --init FILE (detected points are dlib's features)");
  a.options.Check();
}

void RunTrack(TrackArgs a, const GlobalFlags& flags) {
  CheckArgs(a);
  a.options.given_points =
      a.given_points == "skin" ? tracking::GivenPoints::kSkin : tracking::GivenPoints::kFeatures;
  // Outputs are checked before anything is read or written: none may be an input or another output.
  RequireExtension(a.output, {".json"}, "--output", "a .json track");
  RequireOutputFolder(a.output, "--output");
  RequireNotAnInput(a.output, a.video, "--output", "video");
  if (a.init != "auto") RequireNotAnInput(a.output, a.init, "--output", "--init points file");
  if (!a.csv.empty()) {
    RequireExtension(a.csv, {".csv"}, "--csv", "a .csv track");
    RequireOutputFolder(a.csv, "--csv");
    RequireNotAnInput(a.csv, a.video, "--csv", "video");
    RequireNotAnInput(a.csv, a.output, "--csv", "--output track");
    if (a.init != "auto") RequireNotAnInput(a.csv, a.init, "--csv", "--init points file");
  }
  if (!a.overlay.empty()) {
    RequireOutputFolder(a.overlay, "--overlay");
    RequireNotAnInput(a.overlay, a.video, "--overlay", "video");
    RequireNotAnInput(a.overlay, a.output, "--overlay", "--output track");
    if (!a.csv.empty()) RequireNotAnInput(a.overlay, a.csv, "--overlay", "--csv track");
  }
  capture::VideoReaderOptions video_options;
  video_options.autorotate = !a.no_autorotate;
  video_options.threads = flags.threads;
  // The block tracker and the fit read intensity only: without an overlay or colour segmentation
  // the reader delivers the luma plane and skips the BGR conversion (issue 7). The dlib baseline
  // keeps dlib's own input (BGR).
  const bool blocks = a.tracker != "dlib";
  // --threads 1: the fit after the blocks on one thread, and no decoding ahead (same track).
  if (flags.threads == 1) a.options.threads = 1;
  video_options.gray = blocks && a.overlay.empty() && a.options.segment_every == 0;
  std::unique_ptr<capture::FrameSource> source = capture::OpenFrameSource(a.video, video_options);
  // Decoding ahead on its own thread (the second core) while the current frame is tracked.
  if (blocks && flags.threads != 1) {
    source = std::make_unique<capture::PrefetchingSource>(std::move(source));
  }
  const capture::SourceInfo info = source->info();

  tracking::FaceDetectorOptions detector_options;
  if (!a.model.empty()) detector_options.model_path = a.model;
  // The detector (a ~100 MB model) is loaded only when needed: --init auto, dlib, re-detection.
  std::unique_ptr<tracking::FaceLandmarkDetector> detector;
  bool detector_failed = false;
  const auto get_detector = [&](bool required) -> tracking::FaceLandmarkDetector* {
    if (!detector && !detector_failed) {
      try {
        detector = std::make_unique<tracking::FaceLandmarkDetector>(detector_options);
      } catch (const Error&) {
        detector_failed = true;
        if (required) throw;
      }
    }
    return detector.get();
  };

  std::optional<landmarks::Shape> first;
  if (a.init != "auto") first = landmarks::ReadFirstShape(a.init);

  // The track is streamed to its files frame by frame (memory flat with video length); each file
  // replaces its target only at the end of a successful run (Commit / Close below). On an error
  // midway the writers are destroyed while the exception unwinds, which discards their temporary
  // files: neither a half-written track nor a partial overlay replaces an existing file.
  landmarks::SequenceMetadata meta = tracking::TrackMetadata(info);
  meta.source = a.video;
  meta.generator = "expcap " EXPCAP_VERSION " track";
  meta.settings_json = SettingsJson(a);
  landmarks::SequenceJsonWriter json_out(a.output, meta);
  std::optional<landmarks::TrackCsvWriter> csv_out;
  if (!a.csv.empty()) csv_out.emplace(a.csv);
  const auto write_record = [&](const landmarks::FrameRecord& r) {
    json_out.Append(r);
    if (csv_out) csv_out->Append(r);
  };

  std::unique_ptr<capture::VideoWriter> overlay;
  if (!a.overlay.empty()) {
    capture::VideoWriterOptions wo;
    if (info.fps > 0) wo.fps = info.fps;
    overlay = capture::VideoWriter::Open(a.overlay, info.width, info.height, wo);
  }

  ProgressBar bar("track", flags.quiet);
  if (a.tracker == "dlib") {
    tracking::DlibTrackOptions dlib_options;
    dlib_options.max_frames = a.options.max_frames;
    dlib_options.redetect_every = a.dlib_detect_every;
    // The per-frame baseline returns the whole sequence (tracking/dlib_tracker.h); its records
    // are then streamed out like the block tracker's.
    tracking::DlibTrackStats dlib_stats;
    const landmarks::ShapeSequence seq = tracking::DlibTrackVideo(
        *source, *get_detector(true), dlib_options, bar.AsCallback(), &dlib_stats);
    bar.Finish();
    if (!flags.quiet) {
      std::fprintf(stderr,
                   "track: %lld frames, face on %lld, %lld detections; contour crossings on %lld "
                   "frames\n",
                   static_cast<long long>(dlib_stats.frames),
                   static_cast<long long>(dlib_stats.face_found),
                   static_cast<long long>(dlib_stats.detections),
                   static_cast<long long>(dlib_stats.crossing_frames));
    }
    for (const landmarks::FrameRecord& r : seq.frames) write_record(r);
    if (overlay) {
      // The baseline keeps no frames: read the video again for the overlay.
      auto again = capture::OpenFrameSource(a.video, video_options);
      capture::Frame frame;
      size_t k = 0;
      while (k < seq.frames.size() && again->Read(&frame)) {
        overlay->Write(OverlayFrame(frame.bgr, seq.frames[k++]));
      }
    }
  } else {
    if (!first) get_detector(true);
    const tracking::Redetector redetect =
        [&](const cv::Mat& bgr, const std::optional<landmarks::Shape>& last)
        -> std::optional<landmarks::Shape> {
      tracking::FaceLandmarkDetector* d = get_detector(false);
      if (d == nullptr) return std::nullopt;
      return tracking::Redetect(*d, bgr, last);
    };
    const tracking::Refitter refit = [&](const cv::Mat& bgr, const cv::Rect& box)
        -> std::optional<landmarks::Shape> {
      tracking::FaceLandmarkDetector* d = get_detector(false);
      if (d == nullptr) return std::nullopt;
      return d->Refit(bgr, box).shape_in_image;
    };
    const tracking::FrameObserver observer = [&](const capture::Frame& frame,
                                                 const landmarks::FrameRecord& r) {
      write_record(r);
      if (overlay) overlay->Write(OverlayFrame(frame.bgr, r));
    };
    const tracking::TrackVideoStats stats = tracking::TrackVideoStreaming(
        *source, first, redetect, a.options, observer, bar.AsCallback(), refit);
    bar.Finish();
    if (!flags.quiet) {
      std::fprintf(stderr,
                   "track: %lld frames, %lld tracked, %lld lost, %lld re-detections (%.1f ms "
                   "each), %lld re-acquired; matching %.3f ms/frame, %lld refits (%lld on a "
                   "confidence drop, %lld redone after the blocks; %.3f ms/frame); contour "
                   "crossings on %lld frames (%lld "
                   "repaired, %lld written as failed)\n",
                   static_cast<long long>(stats.frames), static_cast<long long>(stats.tracked),
                   static_cast<long long>(stats.lost),
                   static_cast<long long>(stats.redetections),
                   stats.redetect_ms / std::max<int64_t>(1, stats.redetections),
                   static_cast<long long>(stats.reacquisitions),
                   stats.track_ms / std::max<int64_t>(1, stats.frames),
                   static_cast<long long>(stats.refits),
                   static_cast<long long>(stats.refits_on_drop),
                   static_cast<long long>(stats.refits_redone),
                   stats.refit_ms / std::max<int64_t>(1, stats.frames),
                   static_cast<long long>(stats.crossing_frames),
                   static_cast<long long>(stats.crossing_repaired),
                   static_cast<long long>(stats.crossing_marked));
    }
  }
  // The overlay first: its encoder flush is the step most likely to fail.
  if (overlay) overlay->Close();
  json_out.Commit();
  if (csv_out) csv_out->Commit();
}

}  // namespace

void RegisterTrack(CLI::App& app, const GlobalFlags& flags) {
  auto args = std::make_shared<TrackArgs>();
  CLI::App* cmd = app.add_subcommand(
      "track", "Track the 59 feature points through a video (paper 6.1: block matching in the "
               "frame stabilised on the inner eye corners)");
  cmd->add_option("video", args->video, "Video file or image folder")->required();
  cmd->add_option("--init", args->init,
                  "First-frame points: 'auto' (dlib detector) or a points file (.json, .csv, "
                  ".pts with 59 or 68 points)")
      ->capture_default_str();
  cmd->add_option("--given-points", args->given_points,
                  "What the --init FILE points mark: 'features' (where the eye corners, lids, "
                  "lips, brows and jaw outline look to be, as people and dlib mark them) or 'skin' "
                  "(material points: markers on the face, a generated clip's truth); skin trusts "
                  "a point's block while it looks as it did in the first frame (default: features)");
  cmd->add_option("-o,--output", args->output, "Track as JSON (points in image pixels)")
      ->required();
  cmd->add_option("--csv", args->csv, "Also write the track CSV (point-scheme.md)");
  cmd->add_option("--overlay", args->overlay, "Overlay video: points and contours on every frame");
  cmd->add_option("--tracker", args->tracker, "blockmatch (paper 6.1) or dlib (per-frame baseline)")
      ->capture_default_str();
  auto& o = args->options;
  cmd->add_option("--block", o.tracker.match.block, "Block side in pixels (odd)")
      ->capture_default_str();
  cmd->add_option("--search", o.tracker.match.search,
                  "Search range in pixels, stabilised frame")
      ->capture_default_str();
  cmd->add_option("--redetect-every", o.redetect_every,
                  "While the face is lost, try the detector every N frames")
      ->capture_default_str();
  cmd->add_option("--refit-every", o.refit_every,
                  "Fuse dlib's shape predictor with the block matches every N frames (0: off; "
                  "also on a drop of the match confidence)")
      ->capture_default_str();
  cmd->add_option("--max-frames", o.max_frames, "Stop after N frames (-1: all)")
      ->capture_default_str();
  cmd->add_option("--dlib-detect-every", args->dlib_detect_every,
                  "--tracker dlib: run the face detector every N frames, not only when the "
                  "predictor's chain is lost (0; 1: detector + predictor on every frame)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--model", args->model, "dlib 68-point shape predictor model file");
  cmd->add_flag("--no-autorotate", args->no_autorotate,
                "Track the frames as stored, without applying the display-matrix rotation "
                "(points then refer to the stored, possibly sideways, frame)");
  cmd->callback([args, &flags] { RunTrack(*args, flags); });
}

}  // namespace expcap::cli
