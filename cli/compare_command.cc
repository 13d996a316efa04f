// expcap compare TRACK REFERENCE [--plot OUT.png|.svg|.pdf] [--json] [--threshold PCT]: per-frame error
// of a track against a reference (any points file: .json, .csv, .pts), as mean point-to-point
// distance over the reference's inter-ocular distance (outer eye corners). The metric itself is
// landmarks::CompareSequences; this file only parses, prints and plots.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "expcap/base/error.h"
#include "expcap/landmarks/compare.h"
#include "expcap/landmarks/formats.h"
#include "expcap/viz/line_plot.h"

namespace expcap::cli {
namespace {

using landmarks::CompareResult;
using landmarks::Part;

struct CompareArgs {
  std::string track;
  std::string reference;
  std::string plot;
  bool json = false;
  double threshold_pct = 10.0;  // % of IOD
};

std::string Pct(double fraction) {
  if (!std::isfinite(fraction)) return "n/a";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f %%", 100.0 * fraction);
  return buf;
}

// "3-7, 12, 40-41" from sorted frame indices; at most `limit` ranges, then "...".
std::string Ranges(const std::vector<int64_t>& frames, size_t limit = 12) {
  std::string out;
  size_t ranges = 0;
  for (size_t i = 0; i < frames.size();) {
    size_t j = i;
    while (j + 1 < frames.size() && frames[j + 1] == frames[j] + 1) ++j;
    if (ranges == limit) {
      out += ", ...";
      break;
    }
    if (!out.empty()) out += ", ";
    out += std::to_string(frames[i]);
    if (j > i) out += "-" + std::to_string(frames[j]);
    ++ranges;
    i = j + 1;
  }
  return out;
}

std::vector<int64_t> FailedFrames(const CompareResult& r) {
  std::vector<int64_t> out;
  for (const auto& f : r.frames) {
    if (f.track_failed) out.push_back(f.frame_index);
  }
  return out;
}

nlohmann::ordered_json ToJson(const CompareArgs& args, const CompareResult& r) {
  nlohmann::ordered_json j;
  j["track"] = args.track;
  j["reference"] = args.reference;
  j["normalisation"] = "mean point-to-point distance / reference outer-eye-corner distance "
                       "(points 35, 44); values are fractions of that distance";
  j["threshold"] = r.threshold;
  j["frames_evaluated"] = r.frames_evaluated;
  j["frames_compared"] = r.frames_compared;
  j["track_failures"] = r.track_failures;
  j["track_missing"] = r.track_missing;
  j["reference_failures"] = r.reference_failures;
  j["track_unmatched"] = r.track_unmatched;
  j["mean"] = JsonNumber(r.mean_nme);
  j["median"] = JsonNumber(r.median_nme);
  j["p95"] = JsonNumber(r.p95_nme);
  j["worst_frame"] = r.worst_frame_index >= 0 ? nlohmann::ordered_json(r.worst_frame_index)
                                              : nlohmann::ordered_json(nullptr);
  j["worst"] = JsonNumber(r.worst_nme);
  j["fraction_over_threshold"] = r.fraction_over_threshold;
  nlohmann::ordered_json parts = nlohmann::ordered_json::object();
  for (Part p : landmarks::kAllParts) {
    parts[std::string(landmarks::PartName(p))] = JsonNumber(r.part_mean_nme[static_cast<size_t>(p)]);
  }
  j["per_part_mean"] = parts;
  j["failed_frames"] = FailedFrames(r);
  nlohmann::ordered_json frames = nlohmann::ordered_json::array();
  for (const auto& f : r.frames) {
    nlohmann::ordered_json jf;
    jf["frame"] = f.frame_index;
    jf["timestamp"] = f.timestamp_s;
    jf["nme"] = JsonNumber(f.nme);
    jf["failed"] = f.track_failed;
    frames.push_back(jf);
  }
  j["frames"] = frames;
  return j;
}

void PrintText(const CompareArgs& args, const CompareResult& r) {
  std::printf("track:     %s\nreference: %s\n", args.track.c_str(), args.reference.c_str());
  std::printf("error = mean point distance / reference IOD (outer eye corners 35-44)\n\n");
  std::printf("%-26s %lld of %lld reference frames with a face\n", "frames compared",
              static_cast<long long>(r.frames_compared), static_cast<long long>(r.frames_evaluated));
  std::printf("%-26s %lld (success=0: %lld, missing: %lld)\n", "track failures",
              static_cast<long long>(r.track_failures),
              static_cast<long long>(r.track_failures - r.track_missing),
              static_cast<long long>(r.track_missing));
  const auto failed = FailedFrames(r);
  if (!failed.empty()) std::printf("%-26s %s\n", "failed frames", Ranges(failed).c_str());
  if (r.reference_failures > 0) {
    std::printf("%-26s %lld (skipped)\n", "reference frames w/o face",
                static_cast<long long>(r.reference_failures));
  }
  if (r.track_unmatched > 0) {
    std::printf("%-26s %lld (ignored)\n", "track frames w/o reference",
                static_cast<long long>(r.track_unmatched));
  }
  std::printf("%-26s %s\n", "mean error", Pct(r.mean_nme).c_str());
  std::printf("%-26s %s\n", "median error", Pct(r.median_nme).c_str());
  std::printf("%-26s %s\n", "95th percentile", Pct(r.p95_nme).c_str());
  if (r.worst_frame_index >= 0) {
    std::printf("%-26s frame %lld, %s\n", "worst frame", static_cast<long long>(r.worst_frame_index),
                Pct(r.worst_nme).c_str());
  }
  const std::string over = "frames over " + Pct(r.threshold);
  std::printf("%-26s %s (track failures count as over)\n", over.c_str(),
              Pct(r.fraction_over_threshold).c_str());
  std::printf("per-part mean error:\n");
  for (Part p : landmarks::kAllParts) {
    std::printf("  %-24s %s\n", std::string(landmarks::PartName(p)).c_str(),
                Pct(r.part_mean_nme[static_cast<size_t>(p)]).c_str());
  }
}

// Median spacing of the evaluated frames' timestamps, seconds (for drawing one frame's width).
double FrameInterval(const CompareResult& r) {
  std::vector<double> gaps;
  for (size_t i = 1; i < r.frames.size(); ++i) {
    gaps.push_back(r.frames[i].timestamp_s - r.frames[i - 1].timestamp_s);
  }
  return gaps.empty() ? 1.0 : landmarks::Percentile(gaps, 50.0);
}

// "10 %", "7.5 %": a threshold as the user typed it.
std::string ShortPct(double fraction) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g %%", 100.0 * fraction);
  return buf;
}

void WritePlot(const CompareArgs& args, const CompareResult& r) {
  // Time axis from the reference's own timestamps when they increase; frame index otherwise.
  bool use_time = r.frames.size() > 1;
  for (size_t i = 1; i < r.frames.size() && use_time; ++i) {
    use_time = r.frames[i].timestamp_s > r.frames[i - 1].timestamp_s;
  }
  auto x_of = [&](const landmarks::FrameError& f) {
    return use_time ? f.timestamp_s : static_cast<double>(f.frame_index);
  };

  viz::LinePlot plot;
  char title[256];
  std::snprintf(title, sizeof(title), "%s vs %s: mean %s, p95 %s, %lld of %lld frames failed",
                std::filesystem::path(args.track).filename().c_str(),
                std::filesystem::path(args.reference).filename().c_str(), Pct(r.mean_nme).c_str(),
                Pct(r.p95_nme).c_str(), static_cast<long long>(r.track_failures),
                static_cast<long long>(r.frames_evaluated));
  plot.title = title;
  plot.x_title = use_time ? "time (s)" : "frame";

  viz::Panel overall;
  overall.y_title = "error (% of IOD)";
  overall.threshold = 100.0 * r.threshold;
  overall.threshold_label = ShortPct(r.threshold) + " of IOD";
  viz::Series err;
  err.label = "track vs reference";
  for (const auto& f : r.frames) {
    err.x.push_back(x_of(f));
    err.y.push_back(100.0 * f.nme);  // NaN for failures: breaks the line there
  }
  err.markers = r.frames.size() < 60;
  overall.series.push_back(err);
  if (r.track_failures > 0) {
    // Failed frames shaded over the panel's height, one frame interval wide each, so a lost
    // stretch is seen at once (their error has no value to plot).
    const double half = 0.5 * (use_time ? FrameInterval(r) : 1.0);
    viz::XSpans failed;
    failed.label = "track failed (success=0 or missing)";
    for (size_t i = 0; i < r.frames.size(); ++i) {
      const auto& f = r.frames[i];
      if (!f.track_failed) continue;
      if (i > 0 && r.frames[i - 1].track_failed && !failed.ranges.empty()) {
        failed.ranges.back().second = x_of(f) + half;  // extend the current run
      } else {
        failed.ranges.emplace_back(x_of(f) - half, x_of(f) + half);
      }
    }
    overall.spans.push_back(failed);
  }
  plot.panels.push_back(overall);

  // Per-part errors, left and right halves together, so the five curves stay readable.
  struct Group {
    const char* label;
    std::vector<Part> parts;
  };
  const std::vector<Group> groups = {{"jaw", {Part::kJaw}},
                                     {"brows", {Part::kBrowLeft, Part::kBrowRight}},
                                     {"eyes", {Part::kEyeLeft, Part::kEyeRight}},
                                     {"nose", {Part::kNose}},
                                     {"mouth", {Part::kMouth}}};
  viz::Panel parts;
  parts.y_title = "part error (% of IOD)";
  for (const Group& g : groups) {
    viz::Series s;
    s.label = g.label;
    s.line_width = 1.2;
    s.markers = err.markers;  // as above: a lone frame is a dot, else it would not be drawn
    for (const auto& f : r.frames) {
      double sum = 0;
      for (Part p : g.parts) sum += f.part_nme[static_cast<size_t>(p)];
      s.x.push_back(x_of(f));
      s.y.push_back(100.0 * sum / static_cast<double>(g.parts.size()));
    }
    parts.series.push_back(s);
  }
  if (r.frames_compared > 0) plot.panels.push_back(parts);

  viz::WriteLinePlot(plot, args.plot);
}

void RunCompare(const CompareArgs& args) {
  // Checked here in the unit the user typed (% of IOD); CompareOptions holds a fraction.
  Require(std::isfinite(args.threshold_pct) && args.threshold_pct > 0 && args.threshold_pct <= 1000,
          "--threshold: expected a percentage of the IOD in (0, 1000], got " +
              FormatNumber(args.threshold_pct));
  landmarks::CompareOptions options;
  options.threshold = args.threshold_pct / 100.0;
  options.Check();
  if (!args.plot.empty()) {
    RequireExtension(args.plot, {".png", ".svg", ".pdf"}, "--plot", "a .png, .svg or .pdf file name");
    RequireOutputFolder(args.plot, "--plot");
    RequireNotAnInput(args.plot, args.track, "--plot", "track file");
    RequireNotAnInput(args.plot, args.reference, "--plot", "reference file");
  }
  const landmarks::ShapeSequence track = landmarks::ReadAnyPoints(args.track);
  const landmarks::ShapeSequence reference = landmarks::ReadAnyPoints(args.reference);
  const CompareResult result = landmarks::CompareSequences(track, reference, options);
  if (!args.plot.empty()) WritePlot(args, result);
  if (args.json) {
    PrintJson(ToJson(args, result));
  } else {
    PrintText(args, result);
    if (!args.plot.empty()) std::printf("plot written to %s\n", args.plot.c_str());
  }
}

}  // namespace

void RegisterCompare(CLI::App& app, const GlobalFlags& /*flags*/) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* cmd = app.add_subcommand(
      "compare",
      "Per-frame error of a track against a reference (normalised by the reference's "
      "outer-eye-corner distance)");
  cmd->add_option("TRACK", args->track, "Points file to evaluate (.json, .csv or .pts)")->required();
  cmd->add_option("REFERENCE", args->reference, "Reference points file (.json, .csv or .pts)")
      ->required();
  cmd->add_option("--plot", args->plot, "Also draw the error over time to this .png, .svg or .pdf file");
  cmd->add_flag("--json", args->json, "Print JSON instead of text");
  cmd->add_option("--threshold", args->threshold_pct,
                  "Error threshold in % of the IOD for the 'frames over' figure")
      ->capture_default_str();
  cmd->callback([args] { RunCompare(*args); });
}

}  // namespace expcap::cli
