// Line plots people can read, as PNG, SVG or PDF, chosen by the output file's extension; one
// Cairo code path draws all three (antialiased, DejaVu Sans text), so they look the same. A plot is one or more panels stacked vertically that share
// the x axis; each panel has its own y axis, series, optional mean +- std bands and an optional
// horizontal threshold line.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace expcap::viz {

// 8-bit RGB colour (SVG order; PNG drawing converts to BGR).
struct Colour {
  uint8_t r = 0, g = 0, b = 0;
  cv::Scalar Bgr() const { return cv::Scalar(b, g, r); }
  std::string Hex() const;  // "#rrggbb"
};

// A colour-blind-safe palette (Okabe-Ito without yellow); series without a colour take these in
// order.
Colour PaletteColour(int k);

struct Series {
  std::string label{};        // legend text; empty: not in the legend
  std::vector<double> x{}, y{};  // same length; non-finite y values break the line into pieces
  std::optional<Colour> colour{};
  double line_width = 1.5;    // pixels
  bool line = true;           // connect the points
  bool markers = false;       // draw a dot at each point
  // Optional band drawn shaded behind the line, e.g. mean - std and mean + std; same length as x.
  std::vector<double> band_low{}, band_high{};
};

// Shaded vertical stripes over the panel's whole height, e.g. the frames where tracking failed or
// the segments of an expression; drawn beneath the series.
struct XSpans {
  std::string label{};  // legend text; empty: not in the legend
  Colour colour{220, 40, 40};
  double alpha = 0.2;   // opacity of the shading
  std::vector<std::pair<double, double>> ranges{};  // [x_from, x_to] in data units
};

struct Panel {
  std::string y_title{};  // with unit, e.g. "error (% of IOD)"
  std::vector<Series> series{};
  std::optional<double> threshold{};  // horizontal dashed line at this y
  std::string threshold_label{};      // e.g. "10 %"
  std::vector<XSpans> spans{};
  // Fixed y range; otherwise from the data (plus threshold), padded, starting at 0 when all y >= 0.
  std::optional<double> y_min{}, y_max{};
};

struct LinePlot {
  std::string title{};
  std::string x_title{};  // with unit, e.g. "time (s)"
  std::vector<Panel> panels{};
  std::optional<double> x_min{}, x_max{};  // fixed x range; otherwise from the data
};

struct LinePlotOptions {
  int width = 1100;          // pixels
  int panel_height = 320;    // pixels per panel
  double font_scale = 1.0;   // text size relative to the default
  void Check() const;        // throws Error for sizes too small to draw on (< 300 x 150)
};

// The plot as a BGR image of width x (panels * panel_height + margins). Throws Error when there is
// no panel, a series has x/y (or band) of different lengths, or nothing to draw (no finite point
// and no span).
cv::Mat RenderLinePlotPng(const LinePlot& plot, const LinePlotOptions& options = {});
// The same plot as a file's content: `format` "png", "svg" or "pdf" (SVG: one stroked <path> per
// unbroken series piece; text as glyph outlines, so it looks the same without the font).
std::string RenderLinePlot(const LinePlot& plot, const std::string& format,
                           const LinePlotOptions& options = {});
std::string RenderLinePlotSvg(const LinePlot& plot, const LinePlotOptions& options = {});
// Writes .png, .svg or .pdf (by extension, case-insensitive) atomically; other extensions are
// refused.
void WriteLinePlot(const LinePlot& plot, const std::filesystem::path& path,
                   const LinePlotOptions& options = {});

}  // namespace expcap::viz
