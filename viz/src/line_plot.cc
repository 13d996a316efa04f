#include "expcap/viz/line_plot.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>

#include "cairo_canvas.h"
#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"

namespace expcap::viz {
namespace {

using internal::Canvas;
using internal::HAlign;
using internal::TextExtent;
using internal::VAlign;

constexpr Colour kBlack{0, 0, 0};
constexpr Colour kAxis{60, 60, 60};
constexpr Colour kGrid{225, 225, 225};
constexpr Colour kWhite{255, 255, 255};
constexpr Colour kThreshold{200, 30, 30};

struct Range {
  double lo = 0, hi = 1;
};

// "Nice" tick step (1, 2 or 5 times a power of ten) giving about `target` intervals.
double NiceStep(double span, int target) {
  const double raw = span / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / mag;
  const double nice = norm < 1.5 ? 1 : norm < 3 ? 2 : norm < 7 ? 5 : 10;
  return nice * mag;
}

std::vector<double> Ticks(Range r, double step) {
  std::vector<double> t;
  const double first = std::ceil(r.lo / step - 1e-9) * step;
  for (double v = first; v <= r.hi + step * 1e-9; v += step) {
    t.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);
  }
  return t;
}

std::string TickLabel(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

void Extend(Range& r, bool& any, double v) {
  if (!std::isfinite(v)) return;
  if (!any) {
    r.lo = r.hi = v;
    any = true;
  } else {
    r.lo = std::min(r.lo, v);
    r.hi = std::max(r.hi, v);
  }
}

void Validate(const LinePlot& plot) {
  Require(!plot.panels.empty(), "line plot '" + plot.title + "': no panel to draw");
  bool any_point = false;
  for (const Panel& p : plot.panels) {
    for (const Series& s : p.series) {
      Require(s.x.size() == s.y.size(), "line plot series '" + s.label + "': " +
                                            std::to_string(s.x.size()) + " x values but " +
                                            std::to_string(s.y.size()) + " y values");
      Require(s.band_low.size() == s.band_high.size() &&
                  (s.band_low.empty() || s.band_low.size() == s.x.size()),
              "line plot series '" + s.label + "': band must have as many values as x");
      Require(std::isfinite(s.line_width) && s.line_width > 0,
              "line plot series '" + s.label + "': line width must be positive");
      for (size_t i = 0; i < s.x.size(); ++i) {
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) any_point = true;
      }
    }
    for (const XSpans& sp : p.spans) {
      Require(std::isfinite(sp.alpha) && sp.alpha > 0 && sp.alpha <= 1,
              "line plot spans '" + sp.label + "': alpha must be in (0, 1]");
      for (const auto& [from, to] : sp.ranges) {
        Require(std::isfinite(from) && std::isfinite(to) && from <= to,
                "line plot spans '" + sp.label + "': each range needs finite x_from <= x_to");
        any_point = true;  // a plot of nothing but spans (e.g. every frame failed) says something
      }
    }
    if (p.y_min && p.y_max) {
      Require(*p.y_min < *p.y_max, "line plot panel '" + p.y_title + "': y_min must be below y_max");
    }
  }
  Require(any_point, "line plot '" + plot.title + "': no finite data point in any series, no span");
  if (plot.x_min && plot.x_max) {
    Require(*plot.x_min < *plot.x_max, "line plot '" + plot.title + "': x_min must be below x_max");
  }
}

Range XRange(const LinePlot& plot) {
  Range r;
  bool any = false;
  for (const Panel& p : plot.panels) {
    for (const Series& s : p.series) {
      for (size_t i = 0; i < s.x.size(); ++i) {
        if (std::isfinite(s.y[i])) Extend(r, any, s.x[i]);
      }
    }
  }
  // No finite data point: the spans alone give the x range.
  const bool from_data = any;
  for (const Panel& p : plot.panels) {
    for (const XSpans& sp : p.spans) {
      for (const auto& [from, to] : sp.ranges) {
        if (from_data) break;
        Extend(r, any, from);
        Extend(r, any, to);
      }
    }
  }
  if (plot.x_min) r.lo = *plot.x_min;
  if (plot.x_max) r.hi = *plot.x_max;
  if (r.hi <= r.lo) {
    r.lo -= 0.5;
    r.hi += 0.5;
  }
  return r;
}

// The panel's y range, widened to whole tick steps; returns the step too.
Range YRange(const Panel& p, double* step, int target_ticks) {
  Range r;
  bool any = false;
  bool all_non_negative = true;
  for (const Series& s : p.series) {
    for (size_t i = 0; i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i])) continue;
      Extend(r, any, s.y[i]);
      if (!s.band_low.empty()) {
        Extend(r, any, s.band_low[i]);
        Extend(r, any, s.band_high[i]);
      }
    }
  }
  if (p.threshold) Extend(r, any, *p.threshold);
  if (!any) r = {0, 1};
  if (r.lo < 0) all_non_negative = false;
  if (all_non_negative) r.lo = 0;
  if (r.hi <= r.lo) {
    const double pad = std::max(1.0, std::abs(r.hi) * 0.5);
    r.hi += pad;
    if (!all_non_negative) r.lo -= pad;
  }
  // Room above the data for the legend.
  r.hi += 0.08 * (r.hi - r.lo);
  if (p.y_min) r.lo = *p.y_min;
  if (p.y_max) r.hi = *p.y_max;
  *step = NiceStep(r.hi - r.lo, target_ticks);
  if (!p.y_min) r.lo = std::floor(r.lo / *step + 1e-9) * *step;
  if (!p.y_max) r.hi = std::ceil(r.hi / *step - 1e-9) * *step;
  return r;
}

struct Layout {
  int width = 0, height = 0;
  double s = 1;  // font/stroke scale
  double left = 0, right = 0, top = 0, bottom = 0, gap = 0, panel_h = 0;
  double title_px = 0, label_px = 0, tick_px = 0, legend_px = 0;
  std::vector<std::string> title_lines;  // the title, shrunk and wrapped to fit the width
  cv::Rect2d PanelRect(size_t k) const {
    return {left, top + static_cast<double>(k) * (panel_h + gap),
            static_cast<double>(width) - left - right, panel_h};
  }
};

// A long title (compare names two files) is drawn smaller, down to 12 px at scale 1, and then
// broken at spaces into as many lines as it needs, so that no part of it falls off the image.
void FitTitle(const std::string& title, double max_width, double s, double* size_px,
              std::vector<std::string>* lines) {
  lines->clear();
  *size_px = 16 * s;
  if (title.empty()) return;
  const double width = TextExtent(title, *size_px).width;
  if (width <= max_width) {
    lines->push_back(title);
    return;
  }
  *size_px = std::max(12 * s, *size_px * max_width / width);
  std::string line;
  size_t start = 0;
  while (start < title.size()) {
    size_t end = title.find(' ', start);
    if (end == std::string::npos) end = title.size();
    const std::string word = title.substr(start, end - start);
    const std::string candidate = line.empty() ? word : line + " " + word;
    if (!line.empty() && TextExtent(candidate, *size_px).width > max_width) {
      lines->push_back(line);
      line = word;
    } else {
      line = candidate;
    }
    start = end + 1;
  }
  if (!line.empty()) lines->push_back(line);
}

Layout MakeLayout(const LinePlot& plot, const LinePlotOptions& o) {
  Layout l;
  l.s = o.font_scale;
  l.title_px = 16 * l.s;
  l.label_px = 12 * l.s;
  l.tick_px = 10 * l.s;
  l.legend_px = 10.5 * l.s;
  l.width = o.width;
  l.left = 92 * l.s;
  l.right = 28 * l.s;
  FitTitle(plot.title, l.width - 2 * l.right, l.s, &l.title_px, &l.title_lines);
  const double extra_lines = l.title_lines.empty() ? 0.0 : static_cast<double>(l.title_lines.size() - 1);
  l.top = (l.title_lines.empty() ? 20 : 50) * l.s + 1.6 * l.title_px * extra_lines;
  l.bottom = 62 * l.s;
  l.gap = 24 * l.s;
  l.panel_h = o.panel_height;
  const double n = static_cast<double>(plot.panels.size());
  l.height = static_cast<int>(std::lround(l.top + n * l.panel_h + (n - 1) * l.gap + l.bottom));
  return l;
}

Colour SeriesColour(const Series& s, int k) { return s.colour ? *s.colour : PaletteColour(k); }

void DrawPlot(const LinePlot& plot, const LinePlotOptions& o, Canvas& c) {
  const Layout l = MakeLayout(plot, o);
  c.FillRect({0, 0, static_cast<double>(l.width), static_cast<double>(l.height)}, kWhite);
  for (size_t k = 0; k < l.title_lines.size(); ++k) {
    c.Text(l.title_lines[k], {l.width / 2.0, 16 * l.s + 1.6 * l.title_px * static_cast<double>(k)},
           l.title_px, kBlack, HAlign::kCentre, VAlign::kTop);
  }
  const Range xr = XRange(plot);
  const double x_step = NiceStep(xr.hi - xr.lo, std::max(3, static_cast<int>(l.width / (110 * l.s))));
  const std::vector<double> x_ticks = Ticks(xr, x_step);

  for (size_t k = 0; k < plot.panels.size(); ++k) {
    const Panel& p = plot.panels[k];
    const cv::Rect2d rect = l.PanelRect(k);
    double y_step = 1;
    const Range yr = YRange(p, &y_step, std::max(3, static_cast<int>(rect.height / (45 * l.s))));
    auto to_px = [&](double x, double y) {
      return cv::Point2d(rect.x + (x - xr.lo) / (xr.hi - xr.lo) * rect.width,
                         rect.y + rect.height - (y - yr.lo) / (yr.hi - yr.lo) * rect.height);
    };

    // Grid, then data clipped to the panel, then axes and labels on top.
    for (double xt : x_ticks) {
      const double px = to_px(xt, yr.lo).x;
      c.Line({px, rect.y}, {px, rect.y + rect.height}, kGrid, 1, false);
    }
    const std::vector<double> y_ticks = Ticks(yr, y_step);
    for (double yt : y_ticks) {
      const double py = to_px(xr.lo, yt).y;
      c.Line({rect.x, py}, {rect.x + rect.width, py}, kGrid, 1, false);
    }

    c.Clip(rect);
    for (const XSpans& sp : p.spans) {
      for (const auto& [from, to] : sp.ranges) {
        const double x0 = to_px(from, yr.lo).x, x1 = std::max(to_px(to, yr.lo).x, x0 + 1.0);
        c.FillPolygon({{x0, rect.y}, {x1, rect.y}, {x1, rect.y + rect.height}, {x0, rect.y + rect.height}},
                      sp.colour, sp.alpha);
      }
    }
    for (size_t si = 0; si < p.series.size(); ++si) {
      const Series& s = p.series[si];
      if (s.band_low.empty()) continue;
      // One polygon per run of finite band values.
      std::vector<cv::Point2d> upper, lower;
      auto flush = [&] {
        if (upper.size() >= 2) {
          std::vector<cv::Point2d> poly = upper;
          poly.insert(poly.end(), lower.rbegin(), lower.rend());
          c.FillPolygon(poly, SeriesColour(s, static_cast<int>(si)), 0.22);
        }
        upper.clear();
        lower.clear();
      };
      for (size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.band_low[i]) || !std::isfinite(s.band_high[i])) {
          flush();
          continue;
        }
        upper.push_back(to_px(s.x[i], s.band_high[i]));
        lower.push_back(to_px(s.x[i], s.band_low[i]));
      }
      flush();
    }
    if (p.threshold) {
      const double py = to_px(xr.lo, *p.threshold).y;
      c.Line({rect.x, py}, {rect.x + rect.width, py}, kThreshold, 1.5 * l.s, true);
    }
    for (size_t si = 0; si < p.series.size(); ++si) {
      const Series& s = p.series[si];
      const Colour col = SeriesColour(s, static_cast<int>(si));
      std::vector<cv::Point2d> piece;
      auto flush = [&] {
        if (s.line) c.Polyline(piece, col, s.line_width * l.s);
        piece.clear();
      };
      for (size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
          flush();
          continue;
        }
        const cv::Point2d pt = to_px(s.x[i], s.y[i]);
        piece.push_back(pt);
        if (s.markers) c.Dot(pt, 2.6 * l.s, col);
      }
      flush();
    }
    c.Clip(std::nullopt);
    if (p.threshold && !p.threshold_label.empty()) {
      const double py = to_px(xr.lo, *p.threshold).y;
      c.Text(p.threshold_label, {rect.x + 6 * l.s, py - 4 * l.s}, l.tick_px, kThreshold,
             HAlign::kLeft, VAlign::kBaseline);
    }

    // Axes: frame around the panel, ticks and numbers.
    c.StrokeRect(rect, kAxis, 1);
    for (double yt : y_ticks) {
      const double py = to_px(xr.lo, yt).y;
      c.Line({rect.x - 5 * l.s, py}, {rect.x, py}, kAxis, 1, false);
      c.Text(TickLabel(yt, y_step), {rect.x - 8 * l.s, py}, l.tick_px, kBlack, HAlign::kRight,
             VAlign::kMiddle);
    }
    const bool bottom = k + 1 == plot.panels.size();
    for (double xt : x_ticks) {
      const double px = to_px(xt, yr.lo).x;
      c.Line({px, rect.y + rect.height}, {px, rect.y + rect.height + 5 * l.s}, kAxis, 1, false);
      if (bottom) {
        c.Text(TickLabel(xt, x_step), {px, rect.y + rect.height + 9 * l.s}, l.tick_px, kBlack,
               HAlign::kCentre, VAlign::kTop);
      }
    }
    if (!p.y_title.empty()) {
      c.Text(p.y_title, {22 * l.s, rect.y + rect.height / 2}, l.label_px, kBlack, HAlign::kCentre,
             VAlign::kMiddle, true);
    }
    if (bottom && !plot.x_title.empty()) {
      c.Text(plot.x_title, {rect.x + rect.width / 2, rect.y + rect.height + 32 * l.s}, l.label_px,
             kBlack, HAlign::kCentre, VAlign::kTop);
    }

    // Legend, top right inside the panel.
    // Entries: labelled series, then labelled spans (index >= series count).
    std::vector<size_t> entries;
    for (size_t si = 0; si < p.series.size(); ++si) {
      if (!p.series[si].label.empty()) entries.push_back(si);
    }
    for (size_t k = 0; k < p.spans.size(); ++k) {
      if (!p.spans[k].label.empty()) entries.push_back(p.series.size() + k);
    }
    auto entry_label = [&](size_t e) -> const std::string& {
      return e < p.series.size() ? p.series[e].label : p.spans[e - p.series.size()].label;
    };
    if (!entries.empty()) {
      const double row = l.legend_px * 1.9, sample = 26 * l.s, pad = 7 * l.s;
      double text_w = 0;
      for (size_t e : entries) text_w = std::max(text_w, TextExtent(entry_label(e), l.legend_px).width);
      // Several columns if the entries would not fit in the panel's height.
      const size_t max_rows = std::max<size_t>(1, static_cast<size_t>((rect.height - 2 * pad - 10 * l.s) / row));
      const size_t cols = (entries.size() + max_rows - 1) / max_rows;
      const size_t rows = (entries.size() + cols - 1) / cols;
      const double col_w = sample + 6 * l.s + text_w + pad;
      const double box_w = static_cast<double>(cols) * col_w + pad;
      const double box_h = static_cast<double>(rows) * row + pad;
      // The corner that hides the fewest data points (top right when tied).
      const double m = 8 * l.s;
      const std::array<cv::Rect2d, 4> corners = {
          cv::Rect2d(rect.x + rect.width - box_w - m, rect.y + m, box_w, box_h),
          cv::Rect2d(rect.x + m, rect.y + m, box_w, box_h),
          cv::Rect2d(rect.x + rect.width - box_w - m, rect.y + rect.height - box_h - m, box_w, box_h),
          cv::Rect2d(rect.x + m, rect.y + rect.height - box_h - m, box_w, box_h)};
      cv::Rect2d box = corners[0];
      size_t best = std::numeric_limits<size_t>::max();
      for (const cv::Rect2d& candidate : corners) {
        size_t hidden = 0;
        for (const Series& s : p.series) {
          for (size_t i = 0; i < s.x.size(); ++i) {
            if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]) && candidate.contains(to_px(s.x[i], s.y[i]))) {
              ++hidden;
            }
          }
        }
        if (hidden < best) {
          best = hidden;
          box = candidate;
        }
      }
      c.FillRect(box, kWhite);
      c.StrokeRect(box, {190, 190, 190}, 1);
      for (size_t e = 0; e < entries.size(); ++e) {
        const double x0 = box.x + pad + static_cast<double>(e / rows) * col_w;
        const double yc = box.y + pad / 2 + (static_cast<double>(e % rows) + 0.5) * row;
        if (entries[e] >= p.series.size()) {
          const XSpans& sp = p.spans[entries[e] - p.series.size()];
          const double h = l.legend_px * 1.2;
          c.FillPolygon({{x0, yc - h / 2}, {x0 + sample, yc - h / 2}, {x0 + sample, yc + h / 2},
                         {x0, yc + h / 2}},
                        sp.colour, sp.alpha);
          c.Text(sp.label, {x0 + sample + 6 * l.s, yc}, l.legend_px, kBlack, HAlign::kLeft, VAlign::kMiddle);
          continue;
        }
        const Series& s = p.series[entries[e]];
        const Colour col = SeriesColour(s, static_cast<int>(entries[e]));
        if (!s.line && !s.band_low.empty()) {
          // A band-only series: a shaded swatch like the band itself.
          const double h = l.legend_px * 1.2;
          c.FillPolygon({{x0, yc - h / 2}, {x0 + sample, yc - h / 2}, {x0 + sample, yc + h / 2},
                         {x0, yc + h / 2}},
                        col, 0.22);
        }
        if (s.line) c.Line({x0, yc}, {x0 + sample, yc}, col, std::max(2.0, s.line_width) * l.s, false);
        if (s.markers) c.Dot({x0 + sample / 2, yc}, 3 * l.s, col);
        c.Text(s.label, {x0 + sample + 6 * l.s, yc}, l.legend_px, kBlack, HAlign::kLeft, VAlign::kMiddle);
      }
    }
  }
}

// Draws the validated plot on a page of the given format.
void DrawOnPage(const LinePlot& plot, const LinePlotOptions& options, internal::Page& page) {
  Canvas canvas(page.cr());
  DrawPlot(plot, options, canvas);
  canvas.Check("drawing the plot");
}

}  // namespace

std::string Colour::Hex() const {
  char buf[8];
  std::snprintf(buf, sizeof(buf), "#%02x%02x%02x", r, g, b);
  return buf;
}

Colour PaletteColour(int k) {
  // Okabe & Ito (2008) colour-blind-safe palette, without the yellow that vanishes on white.
  static constexpr std::array<Colour, 7> kPalette = {{{0, 114, 178},
                                                      {213, 94, 0},
                                                      {0, 158, 115},
                                                      {204, 121, 167},
                                                      {86, 180, 233},
                                                      {230, 159, 0},
                                                      {0, 0, 0}}};
  const int n = static_cast<int>(kPalette.size());
  return kPalette[static_cast<size_t>(((k % n) + n) % n)];
}

void LinePlotOptions::Check() const {
  Require(width >= 300 && width <= 20000, "line plot width must be 300..20000 pixels, got " +
                                              std::to_string(width));
  Require(panel_height >= 150 && panel_height <= 20000,
          "line plot panel height must be 150..20000 pixels, got " + std::to_string(panel_height));
  Require(std::isfinite(font_scale) && font_scale >= 0.5 && font_scale <= 4.0,
          "line plot font scale must be in 0.5..4");
}

cv::Mat RenderLinePlotPng(const LinePlot& plot, const LinePlotOptions& options) {
  options.Check();
  Validate(plot);
  const Layout l = MakeLayout(plot, options);
  internal::Page page(internal::PageFormat::kPng, l.width, l.height);
  DrawOnPage(plot, options, page);
  return page.Bgr();
}

std::string RenderLinePlot(const LinePlot& plot, const std::string& format,
                           const LinePlotOptions& options) {
  const auto f = internal::FormatOfPath("plot." + format);
  Require(f.has_value(), "unknown plot format '" + format + "' (expected png, svg or pdf)");
  options.Check();
  Validate(plot);
  const Layout l = MakeLayout(plot, options);
  internal::Page page(*f, l.width, l.height);
  DrawOnPage(plot, options, page);
  return page.Finish();
}

std::string RenderLinePlotSvg(const LinePlot& plot, const LinePlotOptions& options) {
  return RenderLinePlot(plot, "svg", options);
}

void WriteLinePlot(const LinePlot& plot, const std::filesystem::path& path,
                   const LinePlotOptions& options) {
  const auto format = internal::FormatOfPath(path);
  Require(format.has_value(), path.string() + ": unknown plot file type '" +
                                  path.extension().string() + "' (expected .png, .svg or .pdf)");
  options.Check();
  Validate(plot);
  const Layout l = MakeLayout(plot, options);
  internal::Page page(*format, l.width, l.height);
  DrawOnPage(plot, options, page);
  WriteFileAtomically(path, page.Finish());
}

}  // namespace expcap::viz
