#include "expcap/viz/face_drawing.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include "cairo_canvas.h"
#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/landmarks/scheme.h"

namespace expcap::viz {
namespace {

using landmarks::Part;
using landmarks::Shape;
using Vec = Eigen::Vector2d;

// Stroke width per unit of the face's inter-ocular distance on the page (stroke_scale 1).
constexpr double kStrokePerIod = 0.025;
constexpr double kBridgeStrokeFactor = 0.6;

bool Finite(const Vec& p) { return std::isfinite(p.x()) && std::isfinite(p.y()); }

// Local positions of the corner points (where upper and lower lid or lip meet) of a closed part.
std::vector<size_t> CornersOf(Part part) {
  static constexpr int kCorners[] = {landmarks::kOuterEyeCornerLeft, landmarks::kInnerEyeCornerLeft,
                                     landmarks::kInnerEyeCornerRight, landmarks::kOuterEyeCornerRight,
                                     landmarks::kMouthCornerLeft, landmarks::kMouthCornerRight};
  const auto idx = landmarks::PartPoints(part);
  std::vector<size_t> out;
  for (size_t k = 0; k < idx.size(); ++k) {
    if (std::find(std::begin(kCorners), std::end(kCorners), idx[k]) != std::end(kCorners)) {
      out.push_back(k);
    }
  }
  return out;
}

// The expcap index of the nose tip, from the scheme's point names (the bridge ends there; the
// nostril base starts at the next point).
int NoseTip() {
  static const int tip = [] {
    for (const auto& p : landmarks::Points()) {
      if (p.name == "nose_tip") return p.index;
    }
    return -1;
  }();
  return tip;
}

// One stroke of a part: point indices in drawing order, closed (a loop) or open. A closed part
// with sharp corners is one closed stroke made of two open pieces; `pieces` holds where the pieces
// begin (local positions), empty for a smooth loop or an open curve.
struct Stroke {
  std::vector<int> points;
  bool closed = false;
  std::vector<size_t> corners;  // closed strokes: positions of sharp corners
  double width_factor = 1.0;
};

std::vector<Stroke> StrokesOf(Part part, const FaceDrawingOptions& o) {
  const auto idx = landmarks::PartPoints(part);
  std::vector<int> all(idx.begin(), idx.end());
  if (part == Part::kNose) {
    const auto tip = std::find(all.begin(), all.end(), NoseTip());
    if (tip == all.end()) return {{all, false, {}, 1.0}};
    std::vector<Stroke> out;
    if (o.nose_bridge) out.push_back({std::vector<int>(all.begin(), tip + 1), false, {}, kBridgeStrokeFactor});
    out.push_back({std::vector<int>(tip + 1, all.end()), false, {}, 1.0});
    return out;
  }
  if (!landmarks::PartIsClosed(part)) return {{all, false, {}, 1.0}};
  Stroke s{all, true, {}, 1.0};
  if (o.sharp_corners) s.corners = CornersOf(part);
  return {s};
}

// Bezier control points of the centripetal Catmull-Rom segment p1 -> p2 with neighbours p0 and p3
// (Yuksel, Schaefer and Keyser 2011: centripetal parametrisation has no cusps or self-intersections
// within a segment, unlike the uniform one on unevenly spaced points).
void CatmullRomControls(const Vec& p0, const Vec& p1, const Vec& p2, const Vec& p3, Vec* b1, Vec* b2) {
  const double l1 = (p1 - p0).norm(), l2 = (p2 - p1).norm(), l3 = (p3 - p2).norm();
  const double d1 = std::sqrt(l1), d2 = std::sqrt(l2), d3 = std::sqrt(l3);
  constexpr double kTiny = 1e-9;
  if (d2 < kTiny) {
    *b1 = p1;
    *b2 = p2;
    return;
  }
  *b1 = d1 < kTiny ? p1 : Vec((l1 * p2 - l2 * p0 + (2 * l1 + 3 * d1 * d2 + l2) * p1) / (3 * d1 * (d1 + d2)));
  *b2 = d3 < kTiny ? p2 : Vec((l3 * p1 - l2 * p3 + (2 * l3 + 3 * d3 * d2 + l2) * p2) / (3 * d3 * (d3 + d2)));
}

// Appends an open smooth curve through pts (page units) to the current path; starts a new sub-path
// when `move`. End tangents from reflected phantom points.
void AppendOpen(cairo_t* cr, const std::vector<Vec>& pts, bool move) {
  const size_t n = pts.size();
  if (n == 0) return;
  if (move) cairo_move_to(cr, pts[0].x(), pts[0].y());
  if (n == 1) {
    cairo_line_to(cr, pts[0].x(), pts[0].y());  // a dot with a round cap
    return;
  }
  for (size_t i = 0; i + 1 < n; ++i) {
    const Vec p0 = i == 0 ? Vec(2 * pts[0] - pts[1]) : pts[i - 1];
    const Vec p3 = i + 2 < n ? pts[i + 2] : Vec(2 * pts[n - 1] - pts[n - 2]);
    Vec b1, b2;
    CatmullRomControls(p0, pts[i], pts[i + 1], p3, &b1, &b2);
    cairo_curve_to(cr, b1.x(), b1.y(), b2.x(), b2.y(), pts[i + 1].x(), pts[i + 1].y());
  }
}

// Appends a closed smooth loop through pts.
void AppendLoop(cairo_t* cr, const std::vector<Vec>& pts) {
  const size_t n = pts.size();
  if (n < 3) {
    AppendOpen(cr, pts, true);
    cairo_close_path(cr);
    return;
  }
  cairo_move_to(cr, pts[0].x(), pts[0].y());
  for (size_t i = 0; i < n; ++i) {
    Vec b1, b2;
    CatmullRomControls(pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n], pts[(i + 2) % n], &b1, &b2);
    const Vec& e = pts[(i + 1) % n];
    cairo_curve_to(cr, b1.x(), b1.y(), b2.x(), b2.y(), e.x(), e.y());
  }
  cairo_close_path(cr);
}

// Appends one stroke of `shape` mapped by page_from_shape. Runs of finite points only: a missing
// point breaks a loop open and an open curve in two.
void AppendStroke(cairo_t* cr, const Stroke& s, const Shape& shape, const landmarks::Affine2d& t) {
  const size_t n = s.points.size();
  std::vector<Vec> page(n);
  std::vector<bool> ok(n);
  bool all_ok = true;
  for (size_t k = 0; k < n; ++k) {
    ok[k] = Finite(shape[s.points[k]]);
    all_ok = all_ok && ok[k];
    if (ok[k]) page[k] = landmarks::Apply(t, shape[s.points[k]]);
  }
  if (s.closed && all_ok) {
    if (s.corners.size() < 2) {
      AppendLoop(cr, page);
      return;
    }
    // Pieces between consecutive corners, each an open curve; together one closed sub-path.
    bool first = true;
    for (size_t c = 0; c < s.corners.size(); ++c) {
      const size_t from = s.corners[c], to = s.corners[(c + 1) % s.corners.size()];
      std::vector<Vec> piece;
      for (size_t k = from;; k = (k + 1) % n) {
        piece.push_back(page[k]);
        if (k == to && piece.size() > 1) break;
      }
      AppendOpen(cr, piece, first);
      first = false;
    }
    cairo_close_path(cr);
    return;
  }
  // Open curve, or a loop with a gap: start right after a missing point so runs are contiguous.
  size_t start = 0;
  if (s.closed) {
    while (start < n && ok[start]) ++start;
    start = (start + 1) % n;
  }
  const size_t count = n;
  std::vector<Vec> run;
  auto flush = [&] {
    AppendOpen(cr, run, true);
    run.clear();
  };
  for (size_t j = 0; j < count; ++j) {
    const size_t k = (start + j) % n;
    if (!ok[k]) {
      flush();
      continue;
    }
    run.push_back(page[k]);
  }
  flush();
}

// The hair mask's outline in page units: outer contours and holes (even-odd fill), each a smooth
// loop. The pixel contour is averaged over 5 neighbours and thinned to every second point first, so
// the staircase of a scaled-up mask does not show and no corner of it overshoots.
void AppendMask(cairo_t* cr, const MaskLayer& layer, const landmarks::Affine2d& page_from_shape) {
  cv::Mat binary;
  cv::threshold(layer.mask, binary, 127, 255, cv::THRESH_BINARY);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(binary, contours, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);
  const landmarks::Affine2d t = landmarks::Compose(page_from_shape, layer.shape_from_mask);
  for (const auto& c : contours) {
    const int n = static_cast<int>(c.size());
    if (n < 3) continue;
    const int half = n >= 12 ? 2 : 0;
    const int step = n >= 12 ? 2 : 1;
    std::vector<Vec> pts;
    pts.reserve(static_cast<size_t>(n / step + 1));
    for (int i = 0; i < n; i += step) {
      Vec sum(0, 0);
      for (int k = -half; k <= half; ++k) {
        const cv::Point& p = c[static_cast<size_t>(((i + k) % n + n) % n)];
        sum += Vec(p.x, p.y);
      }
      pts.push_back(landmarks::Apply(t, sum / (2 * half + 1)));
    }
    AppendLoop(cr, pts);
  }
}

// Stroke width for this shape on the page: from its IOD when both outer eye corners are known,
// else from the page scale of a typical face (IOD ~ 0.4 of the jaw-to-brow box).
double StrokeWidth(const Shape& shape, const landmarks::Affine2d& t, const FaceDrawingOptions& o) {
  const Vec a = shape[landmarks::kInterOcularA], b = shape[landmarks::kInterOcularB];
  double iod_page = 0;
  if (Finite(a) && Finite(b)) iod_page = (landmarks::Apply(t, a) - landmarks::Apply(t, b)).norm();
  if (!(iod_page > 0)) iod_page = 0.3 * std::min(o.width_px, o.height_px);
  return o.stroke_scale * kStrokePerIod * iod_page;
}

// Draws the face (hair, then lines, then points) on the page region at x offset `dx`.
void DrawFace(cairo_t* cr, const Shape& shape, const FaceDrawingOptions& o,
              const FaceDrawingExtras& extras, const landmarks::Affine2d& page_from_shape_in,
              double dx) {
  landmarks::Affine2d t = page_from_shape_in;
  t(0, 2) += dx;
  if (extras.hair) {
    AppendMask(cr, *extras.hair, t);
    cairo_set_fill_rule(cr, CAIRO_FILL_RULE_EVEN_ODD);
    internal::SetColour(cr, o.hair_colour);
    cairo_fill(cr);
    cairo_set_fill_rule(cr, CAIRO_FILL_RULE_WINDING);
  }
  const double width = StrokeWidth(shape, t, o);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  internal::SetColour(cr, o.line_colour);
  for (Part part : landmarks::kAllParts) {
    // One path per stroke width; the nose bridge is thinner, so the nose is two paths when drawn.
    const std::vector<Stroke> strokes = StrokesOf(part, o);
    for (const Stroke& s : strokes) {
      AppendStroke(cr, s, shape, t);
      cairo_set_line_width(cr, width * s.width_factor);
      cairo_stroke(cr);
    }
  }
  if (o.show_points) {
    internal::SetColour(cr, o.point_colour);
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      if (!Finite(shape[i])) continue;
      const Vec p = landmarks::Apply(t, shape[i]);
      cairo_new_sub_path(cr);
      cairo_arc(cr, p.x(), p.y(), 1.2 * width, 0, 2 * M_PI);
    }
    cairo_fill(cr);
  }
  internal::CheckCairo(cairo_status(cr), "drawing the face");
}

int SideWidth(const FaceDrawingOptions& o, const FaceDrawingExtras& extras) {
  if (!extras.side_image_bgr) return 0;
  const cv::Mat& img = *extras.side_image_bgr;
  Require(!img.empty() && img.type() == CV_8UC3, "face drawing: the side image must be 8-bit BGR");
  return std::max(1, static_cast<int>(std::lround(static_cast<double>(img.cols) * o.height_px / img.rows)));
}

void DrawPage(internal::Page& page, const Shape& shape, const FaceDrawingOptions& o,
              const FaceDrawingExtras& extras) {
  const landmarks::Affine2d t =
      extras.page_from_shape ? *extras.page_from_shape : FitPageFromShape(shape, o, extras.hair);
  Require(t.allFinite(), "face drawing: page_from_shape is not finite");
  internal::Canvas canvas(page.cr());
  canvas.FillRect({0, 0, static_cast<double>(page.width()), static_cast<double>(page.height())},
                  o.background);
  const int side = SideWidth(o, extras);
  if (side > 0) canvas.Image(*extras.side_image_bgr, {0, 0, static_cast<double>(side), static_cast<double>(o.height_px)});
  // The drawing's own region: nothing of it spills onto the side image.
  cairo_save(page.cr());
  cairo_rectangle(page.cr(), side, 0, o.width_px, o.height_px);
  cairo_clip(page.cr());
  DrawFace(page.cr(), shape, o, extras, t, side);
  cairo_restore(page.cr());
}

void CheckInputs(const Shape& shape, const FaceDrawingOptions& o, const FaceDrawingExtras& extras) {
  o.Check();
  if (extras.hair) extras.hair->Check();
  int finite = 0;
  for (int i = 0; i < landmarks::kNumPoints; ++i) finite += Finite(shape[i]);
  Require(finite >= 2, "face drawing: the shape has fewer than two finite points");
}

}  // namespace

void FaceDrawingOptions::Check() const {
  Require(width_px >= 16 && width_px <= 16384 && height_px >= 16 && height_px <= 16384,
          "face drawing: page size must be 16..16384 px, got " + std::to_string(width_px) + " x " +
              std::to_string(height_px));
  Require(std::isfinite(margin) && margin >= 0 && margin < 0.45,
          "face drawing: margin must be in [0, 0.45) of the page");
  Require(std::isfinite(stroke_scale) && stroke_scale > 0 && stroke_scale <= 20,
          "face drawing: stroke scale must be in (0, 20]");
}

void MaskLayer::Check() const {
  Require(!mask.empty() && mask.type() == CV_8UC1, "hair layer: expected a non-empty 8-bit single-channel mask");
  Require(shape_from_mask.allFinite() && std::abs(shape_from_mask.block<2, 2>(0, 0).determinant()) > 1e-12,
          "hair layer: shape_from_mask must be finite and invertible");
}

landmarks::Affine2d FitPageFromShape(const Shape& reference, const FaceDrawingOptions& o,
                                     const std::optional<MaskLayer>& hair) {
  o.Check();
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  int n = 0;
  auto extend = [&](const Vec& p) {
    x0 = std::min(x0, p.x());
    y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x());
    y1 = std::max(y1, p.y());
  };
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    if (!Finite(reference[i])) continue;
    extend(reference[i]);
    ++n;
  }
  Require(n >= 2, "face drawing: the reference shape has fewer than two finite points");
  if (hair) {
    hair->Check();
    const cv::Rect box = cv::boundingRect(hair->mask > 127);
    if (box.area() > 0) {
      for (const Vec& corner : {Vec(box.x - 0.5, box.y - 0.5), Vec(box.br().x - 0.5, box.y - 0.5),
                               Vec(box.x - 0.5, box.br().y - 0.5), Vec(box.br().x - 0.5, box.br().y - 0.5)}) {
        extend(landmarks::Apply(hair->shape_from_mask, corner));
      }
    }
  }
  const double bw = x1 - x0, bh = y1 - y0;
  Require(bw > 0 || bh > 0, "face drawing: the reference shape has no extent");
  const double m = o.margin * std::min(o.width_px, o.height_px);
  const double sx = bw > 0 ? (o.width_px - 2 * m) / bw : std::numeric_limits<double>::infinity();
  const double sy = bh > 0 ? (o.height_px - 2 * m) / bh : std::numeric_limits<double>::infinity();
  const double s = std::min(sx, sy);
  landmarks::Affine2d t;
  t << s, 0, o.width_px / 2.0 - s * (x0 + x1) / 2, 0, s, o.height_px / 2.0 - s * (y0 + y1) / 2;
  return t;
}

void WriteFaceDrawing(const Shape& shape, const FaceDrawingOptions& options,
                      const std::filesystem::path& path, const FaceDrawingExtras& extras) {
  const auto format = internal::FormatOfPath(path);
  Require(format.has_value(), path.string() + ": unknown drawing file type '" +
                                  path.extension().string() + "' (expected .svg, .pdf or .png)");
  CheckInputs(shape, options, extras);
  internal::Page page(*format, SideWidth(options, extras) + options.width_px, options.height_px);
  DrawPage(page, shape, options, extras);
  WriteFileAtomically(path, page.Finish());
}

cv::Mat RenderFaceDrawing(const Shape& shape, const FaceDrawingOptions& options,
                          const FaceDrawingExtras& extras) {
  CheckInputs(shape, options, extras);
  internal::Page page(internal::PageFormat::kPng, SideWidth(options, extras) + options.width_px,
                      options.height_px);
  DrawPage(page, shape, options, extras);
  return page.Bgr();
}

// ---------------------------------------------------------------------------------------------
// Contact sheets

void ContactSheetOptions::Check() const {
  Require(columns >= 1 && columns <= 100, "contact sheet: columns must be 1..100");
  Require(cell_width_px >= 16 && cell_width_px <= 8192, "contact sheet: cell width must be 16..8192 px");
  Require(std::isfinite(label_px) && label_px >= 4 && label_px <= 200,
          "contact sheet: label size must be 4..200 px");
  Require(gap_px >= 0 && gap_px <= 1000, "contact sheet: gap must be 0..1000 px");
}

namespace {

struct SheetLayout {
  int width = 0, height = 0;
  double title_h = 0, label_h = 0;
  std::vector<cv::Rect2d> cells;  // where each frame goes
};

SheetLayout LayoutSheet(const std::vector<cv::Mat>& frames, const std::vector<std::string>& labels,
                        const ContactSheetOptions& o) {
  o.Check();
  Require(!frames.empty(), "contact sheet: no frame to show");
  Require(labels.empty() || labels.size() == frames.size(),
          "contact sheet: " + std::to_string(labels.size()) + " labels for " +
              std::to_string(frames.size()) + " frames");
  for (size_t i = 0; i < frames.size(); ++i) {
    const cv::Mat& f = frames[i];
    Require(!f.empty() && f.depth() == CV_8U && (f.channels() == 3 || f.channels() == 1),
            "contact sheet: frame " + std::to_string(i) + " is empty or not 8-bit BGR/grey");
  }
  SheetLayout l;
  const int cols = std::min<int>(o.columns, static_cast<int>(frames.size()));
  const int rows = (static_cast<int>(frames.size()) + cols - 1) / cols;
  l.label_h = labels.empty() ? 0.0 : 2.0 * o.label_px;
  l.title_h = o.title.empty() ? 0.0 : 2.6 * o.label_px;
  const double cw = o.cell_width_px, g = o.gap_px;
  double y = g + l.title_h;
  for (int r = 0; r < rows; ++r) {
    double row_h = 0;
    for (int c = 0; c < cols; ++c) {
      const size_t i = static_cast<size_t>(r * cols + c);
      if (i >= frames.size()) break;
      row_h = std::max(row_h, cw * frames[i].rows / frames[i].cols);
    }
    for (int c = 0; c < cols; ++c) {
      const size_t i = static_cast<size_t>(r * cols + c);
      if (i >= frames.size()) break;
      const double h = cw * frames[i].rows / frames[i].cols;
      l.cells.emplace_back(g + c * (cw + g), y + (row_h - h) / 2, cw, h);
    }
    y += row_h + l.label_h + g;
  }
  l.width = static_cast<int>(std::lround(g + cols * (cw + g)));
  l.height = static_cast<int>(std::lround(y));
  return l;
}

void DrawSheet(internal::Page& page, const SheetLayout& l, const std::vector<cv::Mat>& frames,
               const std::vector<std::string>& labels, const ContactSheetOptions& o) {
  internal::Canvas c(page.cr());
  // A text wider than its room (a label than its cell, the title than the sheet) is drawn smaller
  // so that it fits, rather than running into the next cell or off the page.
  auto fitted = [&c](const std::string& text, double size, double room) {
    const double w = c.TextWidth(text, size);
    return w > room && w > 0 ? size * room / w : size;
  };
  c.FillRect({0, 0, static_cast<double>(l.width), static_cast<double>(l.height)}, o.background);
  if (!o.title.empty()) {
    c.Text(o.title, {l.width / 2.0, o.gap_px + 0.6 * o.label_px},
           fitted(o.title, 1.3 * o.label_px, l.width - 2.0 * o.gap_px), {0, 0, 0},
           internal::HAlign::kCentre, internal::VAlign::kTop);
  }
  for (size_t i = 0; i < frames.size(); ++i) {
    const cv::Rect2d& r = l.cells[i];
    c.Image(frames[i], r);
    c.StrokeRect(r, {200, 200, 200}, 1);
    if (!labels.empty()) {
      // Under the tallest frame of the row: the cell's row bottom.
      double bottom = r.y + r.height;
      for (const cv::Rect2d& other : l.cells) {
        if (std::abs(other.y + other.height / 2 - (r.y + r.height / 2)) < 1e-6) {
          bottom = std::max(bottom, other.y + other.height);
        }
      }
      c.Text(labels[i], {r.x + r.width / 2, bottom + 0.5 * o.label_px},
             fitted(labels[i], o.label_px, r.width + o.gap_px - 2), {0, 0, 0},
             internal::HAlign::kCentre, internal::VAlign::kTop);
    }
  }
  c.Check("drawing the contact sheet");
}

}  // namespace

void WriteContactSheet(const std::vector<cv::Mat>& frames, const std::vector<std::string>& labels,
                       const std::filesystem::path& path, const ContactSheetOptions& options) {
  const auto format = internal::FormatOfPath(path);
  Require(format.has_value(), path.string() + ": unknown contact sheet file type '" +
                                  path.extension().string() + "' (expected .png, .svg or .pdf)");
  const SheetLayout l = LayoutSheet(frames, labels, options);
  internal::Page page(*format, l.width, l.height);
  DrawSheet(page, l, frames, labels, options);
  WriteFileAtomically(path, page.Finish());
}

cv::Mat RenderContactSheet(const std::vector<cv::Mat>& frames, const std::vector<std::string>& labels,
                           const ContactSheetOptions& options) {
  const SheetLayout l = LayoutSheet(frames, labels, options);
  internal::Page page(internal::PageFormat::kPng, l.width, l.height);
  DrawSheet(page, l, frames, labels, options);
  return page.Bgr();
}

}  // namespace expcap::viz
