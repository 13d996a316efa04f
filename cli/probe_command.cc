// expcap probe VIDEO [--json] [--count]: what the capture library sees in a video file or an image
// folder (the same view every other subcommand gets), optionally decoding every frame.
#include <cstdio>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "expcap/base/error.h"
#include "expcap/capture/image_folder_source.h"
#include "expcap/capture/video_reader.h"
#include "progress_bar.h"

namespace expcap::cli {
namespace {

struct ProbeArgs {
  std::string path;
  bool json = false;
  bool count = false;
  bool no_autorotate = false;
};

// Up to 4 decimals without trailing zeros: 53.48 rather than 53.480000000000004.
std::string FormatDecimal(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.4f", value);
  std::string text = buffer;
  while (text.size() > 1 && text.back() == '0') text.pop_back();
  if (!text.empty() && text.back() == '.') text.pop_back();
  return text == "-0" ? "0" : text;
}

void RunProbe(const ProbeArgs& args, const GlobalFlags& flags) {
  capture::VideoReaderOptions video;
  video.autorotate = !args.no_autorotate;
  video.threads = flags.threads;
  // --count decodes every frame but looks at none: luma alone skips the BGR conversion, which
  // cost more than the decoding (swscale 61 % of the CPU of a count of the annotated slice).
  video.gray = args.count;
  auto source = capture::OpenFrameSource(args.path, video);
  const capture::SourceInfo& info = source->info();
  nlohmann::ordered_json out;
  out["path"] = info.path;
  out["width"] = info.width;
  out["height"] = info.height;
  out["fps"] = JsonNumber(info.fps);
  out["duration"] = JsonNumber(info.duration_s);
  out["frame_count"] = info.frame_count;
  out["codec"] = info.codec;
  out["pixel_format"] = info.pixel_format;
  out["rotation"] = info.rotation_deg;
  // What the reader did with it: every command turns frames upright unless --no-autorotate.
  out["autorotation"] = info.applied_rotation_deg;
  out["bit_rate"] = info.bit_rate;

  if (args.count) {
    ProgressBar bar("probe", flags.quiet);
    const ProgressFn progress = bar.AsCallback();
    capture::Frame frame;
    int64_t decoded = 0;
    double first_s = 0.0, last_s = 0.0;
    while (source->Read(&frame)) {
      if (decoded == 0) first_s = frame.timestamp_s;
      last_s = frame.timestamp_s;
      ++decoded;
      ReportProgress(progress, decoded, info.frame_count);
    }
    bar.Finish();
    const auto* reader = dynamic_cast<const capture::VideoReader*>(source.get());
    out["decoded_frames"] = decoded;
    out["corrupt_packets"] = reader != nullptr ? reader->corrupt_packets() : 0;
    out["first_timestamp"] = first_s;
    out["last_timestamp"] = last_s;
  }

  if (args.json) {
    PrintJson(out);
    return;
  }
  for (const auto& [key, value] : out.items()) {
    std::string text = value.is_string()         ? value.get<std::string>()
                       : value.is_number_float() ? FormatDecimal(value.get<double>())
                                                 : value.dump();
    if (key == "duration" || key == "first_timestamp" || key == "last_timestamp") text += " s";
    if (key == "rotation") text += " deg";
    if (key == "autorotation") {
      text = info.applied_rotation_deg == 0 && !info.applied_mirror
                 ? "none"
                 : text + " deg clockwise" + (info.applied_mirror ? ", mirrored" : "") +
                       " (width and height above are upright)";
    }
    if (key == "bit_rate") text += " bit/s";
    if (key == "frame_count" && info.frame_count < 0) text = "unknown (container does not say)";
    if (value.is_null()) text = "unknown";
    std::printf("%-16s %s\n", (key + ":").c_str(), text.c_str());
  }
}

}  // namespace

void RegisterProbe(CLI::App& app, const GlobalFlags& flags) {
  auto args = std::make_shared<ProbeArgs>();
  CLI::App* cmd =
      app.add_subcommand("probe", "Show what expcap reads from a video file or an image folder");
  cmd->add_option("VIDEO", args->path, "Video file (anything FFmpeg demuxes) or image folder")
      ->required();
  cmd->add_flag("--json", args->json, "Print JSON instead of text");
  cmd->add_flag("--count", args->count,
                "Decode every frame; also report decoded_frames, corrupt_packets and the first and "
                "last timestamps");
  cmd->add_flag("--no-autorotate", args->no_autorotate,
                "Report the frames as stored, without applying the display-matrix rotation");
  cmd->callback([args, &flags] { RunProbe(*args, flags); });
}

}  // namespace expcap::cli
