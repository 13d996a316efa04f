#include "cairo_canvas.h"

#include <cairo-pdf.h>
#include <cairo-svg.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>

#include <opencv2/imgproc.hpp>

#include "expcap/base/error.h"

namespace expcap::viz::internal {
namespace {

constexpr const char* kFontFamily = "DejaVu Sans";
// DejaVu Sans: cap height 0.729 em; layout gives sizes as cap heights.
constexpr double kCapHeightPerEm = 0.729;
constexpr double kBoldFromPx = 17.0;

void SelectFont(cairo_t* cr, double size_px) {
  cairo_select_font_face(cr, kFontFamily, CAIRO_FONT_SLANT_NORMAL,
                         size_px >= kBoldFromPx ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size_px / kCapHeightPerEm);
}

// A 1x1 image context for measuring text outside any page (layout runs before drawing).
cairo_t* MeasuringContext() {
  thread_local const SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, 1, 1));
  thread_local const ContextPtr cr(cairo_create(surface.get()));
  CheckCairo(cairo_status(cr.get()), "text measurement");
  return cr.get();
}

cairo_status_t AppendToString(void* closure, const unsigned char* data, unsigned int length) {
  auto* out = static_cast<std::string*>(closure);
  out->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

// An image surface holding a copy of an 8-bit BGR or grey image (RGB24: bytes B, G, R, unused on
// little-endian machines, which is what Cairo's native-endian 32-bit pixels are there).
SurfacePtr SurfaceFromImage(const cv::Mat& image) {
  Require(!image.empty(), "drawing an image: the image is empty");
  Require(image.depth() == CV_8U && (image.channels() == 3 || image.channels() == 1),
          "drawing an image: expected an 8-bit BGR or grey image");
  SurfacePtr s(cairo_image_surface_create(CAIRO_FORMAT_RGB24, image.cols, image.rows));
  CheckCairo(cairo_surface_status(s.get()), "image surface");
  cairo_surface_flush(s.get());
  cv::Mat dst(image.rows, image.cols, CV_8UC4, cairo_image_surface_get_data(s.get()),
              static_cast<size_t>(cairo_image_surface_get_stride(s.get())));
  cv::cvtColor(image, dst, image.channels() == 3 ? cv::COLOR_BGR2BGRA : cv::COLOR_GRAY2BGRA);
  cairo_surface_mark_dirty(s.get());
  return s;
}

}  // namespace

void CheckCairo(cairo_status_t status, const std::string& what) {
  if (status != CAIRO_STATUS_SUCCESS) {
    throw Error(what + ": " + cairo_status_to_string(status));
  }
}

std::optional<PageFormat> FormatOfPath(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (ext == ".png") return PageFormat::kPng;
  if (ext == ".svg") return PageFormat::kSvg;
  if (ext == ".pdf") return PageFormat::kPdf;
  return std::nullopt;
}

struct Page::Stream {
  std::string bytes;
};

Page::Page(PageFormat format, int width, int height)
    : format_(format), width_(width), height_(height), stream_(std::make_unique<Stream>()) {
  Require(width > 0 && height > 0 && width <= 32767 && height <= 32767,
          "page size must be 1..32767 in each direction, got " + std::to_string(width) + " x " +
              std::to_string(height));
  switch (format) {
    case PageFormat::kPng:
      surface_.reset(cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height));
      break;
    case PageFormat::kSvg:
      surface_.reset(cairo_svg_surface_create_for_stream(AppendToString, &stream_->bytes, width, height));
      break;
    case PageFormat::kPdf:
      surface_.reset(cairo_pdf_surface_create_for_stream(AppendToString, &stream_->bytes, width, height));
      break;
  }
  CheckCairo(cairo_surface_status(surface_.get()), "creating a drawing surface");
  if (format == PageFormat::kSvg) {
    // Lengths in user units (no "pt" suffix): 1 unit = 1 pixel of the same drawing as PNG.
    cairo_svg_surface_set_document_unit(surface_.get(), CAIRO_SVG_UNIT_PX);
  }
  cr_.reset(cairo_create(surface_.get()));
  CheckCairo(cairo_status(cr_.get()), "creating a drawing context");
}

Page::~Page() = default;

std::string Page::Finish() {
  CheckCairo(cairo_status(cr_.get()), "drawing");
  if (format_ == PageFormat::kPng) {
    cairo_surface_flush(surface_.get());
    std::string png;
    CheckCairo(cairo_surface_write_to_png_stream(surface_.get(), AppendToString, &png),
               "PNG encoding");
    return png;
  }
  cairo_show_page(cr_.get());
  cr_.reset();
  cairo_surface_finish(surface_.get());
  CheckCairo(cairo_surface_status(surface_.get()),
             format_ == PageFormat::kSvg ? "SVG writing" : "PDF writing");
  return std::move(stream_->bytes);
}

cv::Mat Page::Bgr() {
  Require(format_ == PageFormat::kPng, "internal: only an image page has pixels");
  CheckCairo(cairo_status(cr_.get()), "drawing");
  cairo_surface_flush(surface_.get());
  const cv::Mat bgra(height_, width_, CV_8UC4, cairo_image_surface_get_data(surface_.get()),
                     static_cast<size_t>(cairo_image_surface_get_stride(surface_.get())));
  cv::Mat bgr;
  cv::cvtColor(bgra, bgr, cv::COLOR_BGRA2BGR);
  return bgr;
}

FrameSurface::FrameSurface(cv::Mat& image_bgr) : image_(image_bgr) {
  Require(!image_bgr.empty() && image_bgr.type() == CV_8UC3, "drawing: expected an 8-bit BGR image");
  surface_.reset(cairo_image_surface_create(CAIRO_FORMAT_RGB24, image_bgr.cols, image_bgr.rows));
  CheckCairo(cairo_surface_status(surface_.get()), "frame surface");
  cairo_surface_flush(surface_.get());
  cv::Mat dst(image_bgr.rows, image_bgr.cols, CV_8UC4, cairo_image_surface_get_data(surface_.get()),
              static_cast<size_t>(cairo_image_surface_get_stride(surface_.get())));
  cv::cvtColor(image_bgr, dst, cv::COLOR_BGR2BGRA);
  cairo_surface_mark_dirty(surface_.get());
  cr_.reset(cairo_create(surface_.get()));
  CheckCairo(cairo_status(cr_.get()), "frame drawing context");
}

void FrameSurface::Commit() {
  CheckCairo(cairo_status(cr_.get()), "drawing on a frame");
  cairo_surface_flush(surface_.get());
  const cv::Mat src(image_.rows, image_.cols, CV_8UC4, cairo_image_surface_get_data(surface_.get()),
                    static_cast<size_t>(cairo_image_surface_get_stride(surface_.get())));
  cv::cvtColor(src, image_, cv::COLOR_BGRA2BGR);
}

cv::Size2d TextExtent(const std::string& text, double size_px) {
  cairo_t* cr = MeasuringContext();
  SelectFont(cr, size_px);
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  return {e.x_advance, size_px};
}

void SetColour(cairo_t* cr, Colour c, double alpha) {
  cairo_set_source_rgba(cr, c.r / 255.0, c.g / 255.0, c.b / 255.0, alpha);
}

void Canvas::Check(const std::string& what) const { CheckCairo(cairo_status(cr_), what); }

void Canvas::FillRect(const cv::Rect2d& r, Colour c, double alpha) {
  SetColour(cr_, c, alpha);
  cairo_rectangle(cr_, r.x, r.y, r.width, r.height);
  cairo_fill(cr_);
}

void Canvas::StrokeRect(const cv::Rect2d& r, Colour c, double width) {
  SetColour(cr_, c);
  cairo_set_line_width(cr_, width);
  cairo_rectangle(cr_, r.x, r.y, r.width, r.height);
  cairo_stroke(cr_);
}

void Canvas::Line(cv::Point2d a, cv::Point2d b, Colour c, double width, bool dashed) {
  SetColour(cr_, c);
  cairo_set_line_width(cr_, width);
  cairo_set_line_cap(cr_, CAIRO_LINE_CAP_BUTT);
  if (dashed) {
    static constexpr double kDash[] = {8.0, 5.0};
    cairo_set_dash(cr_, kDash, 2, 0.0);
  }
  cairo_move_to(cr_, a.x, a.y);
  cairo_line_to(cr_, b.x, b.y);
  cairo_stroke(cr_);
  if (dashed) cairo_set_dash(cr_, nullptr, 0, 0.0);
}

void Canvas::Polyline(const std::vector<cv::Point2d>& pts, Colour c, double width) {
  if (pts.size() < 2) return;
  SetColour(cr_, c);
  cairo_set_line_width(cr_, width);
  cairo_set_line_join(cr_, CAIRO_LINE_JOIN_ROUND);
  cairo_move_to(cr_, pts[0].x, pts[0].y);
  for (size_t i = 1; i < pts.size(); ++i) cairo_line_to(cr_, pts[i].x, pts[i].y);
  cairo_stroke(cr_);
  cairo_set_line_join(cr_, CAIRO_LINE_JOIN_MITER);
}

void Canvas::FillPolygon(const std::vector<cv::Point2d>& pts, Colour c, double alpha) {
  if (pts.size() < 3) return;
  SetColour(cr_, c, alpha);
  cairo_move_to(cr_, pts[0].x, pts[0].y);
  for (size_t i = 1; i < pts.size(); ++i) cairo_line_to(cr_, pts[i].x, pts[i].y);
  cairo_close_path(cr_);
  cairo_fill(cr_);
}

void Canvas::Dot(cv::Point2d centre, double radius, Colour c) {
  SetColour(cr_, c);
  cairo_new_sub_path(cr_);
  cairo_arc(cr_, centre.x, centre.y, radius, 0, 2 * M_PI);
  cairo_fill(cr_);
}

void Canvas::Text(const std::string& text, cv::Point2d at, double size_px, Colour c, HAlign h,
                  VAlign v, bool vertical) {
  if (text.empty()) return;
  SelectFont(cr_, size_px);
  cairo_text_extents_t e;
  cairo_text_extents(cr_, text.c_str(), &e);
  cairo_save(cr_);
  SetColour(cr_, c);
  cairo_translate(cr_, at.x, at.y);
  double x = 0, y = 0;
  if (vertical) {
    cairo_rotate(cr_, -M_PI / 2);
    x = -e.x_advance / 2;
    y = size_px / 2;
  } else {
    if (h == HAlign::kCentre) x = -e.x_advance / 2;
    if (h == HAlign::kRight) x = -e.x_advance;
    if (v == VAlign::kTop) y = size_px;
    if (v == VAlign::kMiddle) y = size_px / 2;
  }
  cairo_move_to(cr_, x, y);
  cairo_show_text(cr_, text.c_str());
  cairo_restore(cr_);
}

double Canvas::TextWidth(const std::string& text, double size_px) {
  if (text.empty()) return 0;
  SelectFont(cr_, size_px);
  cairo_text_extents_t e;
  cairo_text_extents(cr_, text.c_str(), &e);
  return e.x_advance;
}

void Canvas::Image(const cv::Mat& image, const cv::Rect2d& where) {
  const SurfacePtr s = SurfaceFromImage(image);
  cairo_save(cr_);
  cairo_rectangle(cr_, where.x, where.y, where.width, where.height);
  cairo_clip(cr_);
  cairo_translate(cr_, where.x, where.y);
  cairo_scale(cr_, where.width / image.cols, where.height / image.rows);
  cairo_set_source_surface(cr_, s.get(), 0, 0);
  cairo_pattern_set_filter(cairo_get_source(cr_), CAIRO_FILTER_BILINEAR);
  cairo_paint(cr_);
  cairo_restore(cr_);
}

void Canvas::Clip(std::optional<cv::Rect2d> r) {
  if (clipping_) cairo_restore(cr_);
  clipping_ = false;
  if (!r) return;
  cairo_save(cr_);
  cairo_rectangle(cr_, r->x, r->y, r->width, r->height);
  cairo_clip(cr_);
  clipping_ = true;
}

}  // namespace expcap::viz::internal
