// expcap plot MOTION|EXPRESSION -o OUT.png|OUT.svg|OUT.pdf [--points 47,53] [--parts mouth,brow_left]:
// displacement trajectories of chosen points or parts over time, x and y in two panels, in the
// canonical frame; an expression's mean is drawn with its +- 1 standard deviation band.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "expcap/averaging/expression.h"
#include "expcap/base/error.h"
#include "expcap/landmarks/scheme.h"
#include "expcap/normalize/json_util.h"
#include "expcap/normalize/motion.h"
#include "expcap/viz/line_plot.h"

namespace expcap::cli {
namespace {

struct PlotArgs {
  std::string input;
  std::string output;
  std::vector<int> points;
  std::vector<std::string> parts;
  int width = 1100;
  int panel_height = 320;
};

// What one series follows: a point, or the mean of a part's points.
struct Selection {
  std::string label;
  std::vector<int> indices;
};

std::vector<Selection> Selections(const PlotArgs& args) {
  std::vector<Selection> out;
  for (int i : args.points) {
    Require(i >= 0 && i < landmarks::kNumPoints,
            "--points: point " + std::to_string(i) + " is outside 0..58");
    out.push_back({"point " + std::to_string(i) + " (" + std::string(landmarks::Point(i).name) + ")",
                   {i}});
  }
  for (const std::string& name : args.parts) {
    const auto part = landmarks::PartFromName(name);
    Require(part.has_value(), "--parts: unknown part '" + name +
                                  "' (jaw, brow_left, brow_right, nose, eye_left, eye_right, "
                                  "mouth)");
    const auto indices = landmarks::PartPoints(*part);
    out.push_back({name + " (mean of " + std::to_string(indices.size()) + " points)",
                   std::vector<int>(indices.begin(), indices.end())});
  }
  if (out.empty()) {
    for (int i : {landmarks::kMouthCornerLeft, landmarks::kMouthCornerRight,
                  landmarks::kUpperLipTop, landmarks::kLowerLipBottom}) {
      out.push_back({"point " + std::to_string(i) + " (" + std::string(landmarks::Point(i).name) +
                         ")",
                     {i}});
    }
  }
  return out;
}

// Mean over `indices` of axis `axis` of a shape.
double MeanAxis(const landmarks::Shape& s, const std::vector<int>& indices, int axis) {
  double sum = 0;
  for (int i : indices) sum += s[i][axis];
  return sum / static_cast<double>(indices.size());
}

viz::LinePlot TwoPanels(const std::string& title) {
  viz::LinePlot plot;
  plot.title = title;
  plot.x_title = "time (s)";
  plot.panels.resize(2);
  plot.panels[0].y_title = "dx (canonical ~ IOD)";
  plot.panels[1].y_title = "dy (canonical ~ IOD, + down)";
  return plot;
}

viz::LinePlot PlotMotion(const normalize::Motion& motion, const std::vector<Selection>& sel,
                         const std::string& name) {
  viz::LinePlot plot = TwoPanels(
      "motion " + name + ", neutral frame " +
      std::to_string(motion.frames[static_cast<size_t>(motion.neutral_index)].frame_index) +
      ", method " + std::string(normalize::MethodName(motion.method)));
  for (size_t s = 0; s < sel.size(); ++s) {
    for (int axis = 0; axis < 2; ++axis) {
      viz::Series series;
      series.label = sel[s].label;
      series.colour = viz::PaletteColour(static_cast<int>(s));
      for (const auto& f : motion.frames) {
        series.x.push_back(f.timestamp_s);
        // Invalid frames are NaN: the line breaks there rather than inventing motion.
        series.y.push_back(MeanAxis(f.displacement, sel[s].indices, axis));
      }
      plot.panels[static_cast<size_t>(axis)].series.push_back(std::move(series));
    }
  }
  return plot;
}

viz::LinePlot PlotExpression(const averaging::Expression& e, const std::vector<Selection>& sel,
                             const std::string& name) {
  viz::LinePlot plot = TwoPanels(
      std::string(averaging::ExpressionKindName(e.kind)) + " expression '" + e.name + "' (" +
      name + ", " + std::to_string(e.contributors.size()) + " recording(s), band: +-1 std)");
  for (size_t s = 0; s < sel.size(); ++s) {
    for (int axis = 0; axis < 2; ++axis) {
      viz::Series series;
      series.label = sel[s].label;
      series.colour = viz::PaletteColour(static_cast<int>(s));
      for (int k = 0; k < e.num_frames(); ++k) {
        const double mean =
            MeanAxis(e.mean_displacement[static_cast<size_t>(k)], sel[s].indices, axis);
        // For a part, the mean of its points' standard deviations: an upper bound of the spread
        // of the part's mean.
        const double sd =
            MeanAxis(e.stddev_displacement[static_cast<size_t>(k)], sel[s].indices, axis);
        series.x.push_back(k / e.fps);
        series.y.push_back(mean);
        if (e.kind == averaging::ExpressionKind::kAverage) {
          series.band_low.push_back(mean - sd);
          series.band_high.push_back(mean + sd);
        }
      }
      plot.panels[static_cast<size_t>(axis)].series.push_back(std::move(series));
    }
  }
  return plot;
}

void RunPlot(const PlotArgs& args) {
  const std::vector<Selection> sel = Selections(args);
  const std::string text = normalize::jsonio::ReadFileText(args.input);
  const nlohmann::json root = normalize::jsonio::Parse(text, args.input);
  const std::string format = root.is_object() && root.contains("format") &&
                                     root["format"].is_string()
                                 ? root["format"].get<std::string>()
                                 : "";
  viz::LinePlot plot;
  if (format == normalize::kMotionFormat) {
    plot = PlotMotion(normalize::MotionFromJsonText(text, args.input), sel, args.input);
  } else if (format == averaging::kExpressionFormat) {
    plot = PlotExpression(averaging::ExpressionFromJsonText(text, args.input), sel, args.input);
  } else {
    throw Error(args.input + ": neither a motion file (\"format\":\"expcap-motion\") nor an "
                "expression file (\"format\":\"expcap-expression\")");
  }
  viz::LinePlotOptions options;
  options.width = args.width;
  options.panel_height = args.panel_height;
  options.Check();
  viz::WriteLinePlot(plot, args.output, options);
  std::printf("%s: %zu series in 2 panels\n", args.output.c_str(), sel.size());
}

}  // namespace

void RegisterPlot(CLI::App& app, const GlobalFlags& /*flags*/) {
  auto args = std::make_shared<PlotArgs>();
  CLI::App* cmd = app.add_subcommand(
      "plot",
      "Plot displacement trajectories of points or parts of a motion or expression file (x and "
      "y panels; an average with its spread band)");
  cmd->add_option("input", args->input, "Motion (expcap normalize) or expression file (.json)")
      ->required();
  cmd->add_option("-o,--output", args->output, "Plot to write (.png, .svg or .pdf)")->required();
  cmd->add_option("--points", args->points, "Point indices, e.g. 47,53 (default: mouth corners "
                                            "and lip centres)")
      ->delimiter(',');
  cmd->add_option("--parts", args->parts,
                  "Parts (mean of their points), e.g. mouth,brow_left")
      ->delimiter(',');
  cmd->add_option("--width", args->width, "Image width, pixels")->capture_default_str();
  cmd->add_option("--panel-height", args->panel_height, "Height of each panel, pixels")
      ->capture_default_str();
  cmd->callback([args] { RunPlot(*args); });
}

}  // namespace expcap::cli
