// expcap segment MOTION [--plot OUT.png] [--json]: the expression segments (onset, apex, offset)
// of a motion file, found from the motion magnitude over time, optionally plotted.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "expcap/base/error.h"
#include "expcap/normalize/motion.h"
#include "expcap/normalize/segments.h"
#include "expcap/viz/line_plot.h"

namespace expcap::cli {
namespace {

struct SegmentArgs {
  std::string motion;
  std::string plot;
  bool json = false;
  normalize::SegmentOptions options;
};

void WriteMagnitudePlot(const normalize::Motion& motion,
                        const std::vector<normalize::Segment>& segments,
                        const normalize::SegmentOptions& options, const std::string& path,
                        const std::string& title) {
  const std::vector<double> raw = normalize::MotionMagnitude(motion);
  const std::vector<double> smooth = normalize::SmoothedMagnitude(motion, options);
  std::vector<double> t;
  for (const auto& f : motion.frames) t.push_back(f.timestamp_s);
  double top = 0;
  for (double v : raw) {
    if (std::isfinite(v)) top = std::max(top, v);
  }
  viz::Panel panel;
  panel.y_title = "RMS displacement (canonical ~ IOD)";
  for (size_t s = 0; s < segments.size(); ++s) {
    viz::Series shade;
    shade.label = s == 0 ? "segments (onset..offset)" : "";
    shade.line = false;
    shade.colour = viz::Colour{110, 110, 110};  // drawn at low opacity by viz
    for (int k = segments[s].onset; k <= segments[s].offset; ++k) {
      shade.x.push_back(t[static_cast<size_t>(k)]);
      shade.y.push_back(0.0);
      shade.band_low.push_back(0.0);
      shade.band_high.push_back(top * 1.05);
    }
    panel.series.push_back(std::move(shade));
  }
  viz::Series raw_series;
  raw_series.label = "per frame";
  raw_series.x = t;
  raw_series.y = raw;
  raw_series.colour = viz::PaletteColour(0);
  raw_series.line_width = 1.0;
  panel.series.push_back(std::move(raw_series));
  viz::Series smooth_series;
  smooth_series.label = "smoothed";
  smooth_series.x = t;
  smooth_series.y = smooth;
  smooth_series.colour = viz::PaletteColour(1);
  smooth_series.line_width = 2.0;
  panel.series.push_back(std::move(smooth_series));
  viz::Series apex;
  apex.label = "apex";
  apex.line = false;
  apex.markers = true;
  apex.colour = viz::PaletteColour(2);
  for (const auto& s : segments) {
    apex.x.push_back(t[static_cast<size_t>(s.apex)]);
    apex.y.push_back(s.peak_magnitude);
  }
  if (!apex.x.empty()) panel.series.push_back(std::move(apex));
  viz::LinePlot plot;
  plot.title = title;
  plot.x_title = "time (s)";
  plot.panels.push_back(std::move(panel));
  viz::WriteLinePlot(plot, path);
}

void RunSegment(const SegmentArgs& args) {
  args.options.Check();
  const normalize::Motion motion = normalize::ReadMotionJson(args.motion);
  const std::vector<normalize::Segment> segments = normalize::FindSegments(motion, args.options);
  if (!args.plot.empty()) {
    WriteMagnitudePlot(motion, segments, args.options, args.plot,
                       "motion magnitude of " + args.motion + " (" +
                           std::to_string(segments.size()) + " segments)");
  }
  auto frame = [&](int k) { return motion.frames[static_cast<size_t>(k)]; };
  if (args.json) {
    nlohmann::ordered_json out = nlohmann::ordered_json::array();
    for (const auto& s : segments) {
      out.push_back({{"onset_index", s.onset},
                     {"apex_index", s.apex},
                     {"offset_index", s.offset},
                     {"onset_frame", frame(s.onset).frame_index},
                     {"apex_frame", frame(s.apex).frame_index},
                     {"offset_frame", frame(s.offset).frame_index},
                     {"onset_s", frame(s.onset).timestamp_s},
                     {"apex_s", frame(s.apex).timestamp_s},
                     {"offset_s", frame(s.offset).timestamp_s},
                     {"peak_magnitude", s.peak_magnitude}});
    }
    std::cout << out.dump(2) << "\n";
    return;
  }
  std::printf("%zu segment(s) in %s\n", segments.size(), args.motion.c_str());
  if (segments.empty()) return;
  std::printf("%4s %10s %10s %10s %9s %9s %9s %12s\n", "#", "onset", "apex", "offset", "onset_s",
              "apex_s", "offset_s", "peak (can.)");
  for (size_t i = 0; i < segments.size(); ++i) {
    const auto& s = segments[i];
    std::printf("%4zu %10lld %10lld %10lld %9.3f %9.3f %9.3f %12.4f\n", i,
                static_cast<long long>(frame(s.onset).frame_index),
                static_cast<long long>(frame(s.apex).frame_index),
                static_cast<long long>(frame(s.offset).frame_index), frame(s.onset).timestamp_s,
                frame(s.apex).timestamp_s, frame(s.offset).timestamp_s, s.peak_magnitude);
  }
}

}  // namespace

void RegisterSegment(CLI::App& app, const GlobalFlags& /*flags*/) {
  auto args = std::make_shared<SegmentArgs>();
  CLI::App* cmd = app.add_subcommand(
      "segment",
      "Find the expression segments (onset, apex, offset) of a motion file from its motion "
      "magnitude over time");
  cmd->add_option("motion", args->motion, "Motion file (expcap normalize)")->required();
  cmd->add_option("--plot", args->plot, "Also plot the magnitude and segments (.png, .svg or .pdf)");
  cmd->add_flag("--json", args->json, "Print the segments as JSON");
  cmd->add_option("--smoothing", args->options.smoothing_s,
                  "Gaussian smoothing of the magnitude, seconds (sigma)")
      ->capture_default_str();
  cmd->add_option("--low", args->options.low_factor,
                  "Low hysteresis threshold, in noise units above the floor")
      ->capture_default_str();
  cmd->add_option("--high", args->options.high_factor,
                  "High hysteresis threshold, in noise units above the floor")
      ->capture_default_str();
  cmd->add_option("--min-peak", args->options.min_peak,
                  "Smallest peak above the floor that counts as an expression, canonical units")
      ->capture_default_str();
  cmd->add_option("--min-duration", args->options.min_duration_s, "Shortest segment, seconds")
      ->capture_default_str();
  cmd->add_option("--merge-gap", args->options.merge_gap_s,
                  "Merge segments closer than this, seconds")
      ->capture_default_str();
  cmd->callback([args] { RunSegment(*args); });
}

}  // namespace expcap::cli
