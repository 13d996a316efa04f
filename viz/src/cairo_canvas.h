// Private: the one renderer of viz/. Cairo surfaces for PNG (an image surface), SVG and PDF
// (vector surfaces streamed into memory), owned through RAII wrappers whose every C call has its
// status checked, and a small Canvas over a cairo_t with the drawing primitives the plots and face
// drawings need. Coordinates are page units (pixels for PNG; SVG/PDF user units = points, one per
// pixel of the same drawing), origin top-left, y down. No Cairo header leaves viz/src.
#pragma once

#include <cairo.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "expcap/viz/line_plot.h"

namespace expcap::viz::internal {

// Throws Error("<what>: <cairo's message>") unless status is CAIRO_STATUS_SUCCESS.
void CheckCairo(cairo_status_t status, const std::string& what);

struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};
struct PatternDeleter {
  void operator()(cairo_pattern_t* p) const { cairo_pattern_destroy(p); }
};
using SurfacePtr = std::unique_ptr<cairo_surface_t, SurfaceDeleter>;
using ContextPtr = std::unique_ptr<cairo_t, ContextDeleter>;
using PatternPtr = std::unique_ptr<cairo_pattern_t, PatternDeleter>;

// What a page is written as; chosen from an output path's extension.
enum class PageFormat { kPng, kSvg, kPdf };
// ".png", ".svg", ".pdf" (case-insensitive) -> format; anything else: nullopt.
std::optional<PageFormat> FormatOfPath(const std::filesystem::path& path);

// A surface of width x height page units and the bytes a vector surface streams out. For kPng the
// surface is an opaque RGB24 image (what RenderBgr reads); vector surfaces fill `bytes` as Cairo
// writes them, completely once Finish() has run.
class Page {
 public:
  Page(PageFormat format, int width, int height);
  ~Page();
  Page(const Page&) = delete;
  Page& operator=(const Page&) = delete;

  cairo_t* cr() { return cr_.get(); }
  PageFormat format() const { return format_; }
  int width() const { return width_; }
  int height() const { return height_; }

  // Ends drawing and returns the file content (PNG bytes, SVG text or PDF bytes). Throws Error on
  // any Cairo failure. Call once.
  std::string Finish();
  // kPng only: the drawing as an 8-bit BGR image (copy). Throws Error on any Cairo failure.
  cv::Mat Bgr();

 private:
  struct Stream;
  PageFormat format_;
  int width_, height_;
  std::unique_ptr<Stream> stream_;
  SurfacePtr surface_;
  ContextPtr cr_;
};

// An existing 8-bit BGR image as a Cairo drawing target: its pixels are copied into an RGB24 image
// surface, drawn on, and copied back by Commit() (about 0.2 ms each way for 640 x 480).
class FrameSurface {
 public:
  explicit FrameSurface(cv::Mat& image_bgr);
  cairo_t* cr() { return cr_.get(); }
  // Copies the drawing back into the image. Throws Error on any Cairo failure.
  void Commit();

 private:
  cv::Mat& image_;
  SurfacePtr surface_;
  ContextPtr cr_;
};

enum class HAlign { kLeft, kCentre, kRight };
enum class VAlign { kTop, kMiddle, kBaseline };

// Width and cap height (page units) of `text` set at cap height `size_px` in DejaVu Sans (bold
// from 17 px up, as drawn); Cairo's own metrics, so layout matches every output format.
cv::Size2d TextExtent(const std::string& text, double size_px);

// Drawing primitives on a cairo_t (not owned). Every call leaves the context's state as it found
// it, except Clip.
class Canvas {
 public:
  explicit Canvas(cairo_t* cr) : cr_(cr) {}
  cairo_t* cr() { return cr_; }

  void FillRect(const cv::Rect2d& r, Colour c, double alpha = 1.0);
  void StrokeRect(const cv::Rect2d& r, Colour c, double width);
  void Line(cv::Point2d a, cv::Point2d b, Colour c, double width, bool dashed);
  void Polyline(const std::vector<cv::Point2d>& pts, Colour c, double width);
  void FillPolygon(const std::vector<cv::Point2d>& pts, Colour c, double alpha);
  void Dot(cv::Point2d centre, double radius, Colour c);
  // Text with its anchor at `at`; `vertical` rotates it 90 degrees counter-clockwise (reads bottom
  // to top), anchored at its centre. `size_px` is the cap height.
  void Text(const std::string& text, cv::Point2d at, double size_px, Colour c, HAlign h, VAlign v,
            bool vertical = false);
  // The width `text` takes at cap height `size_px` (its advance), page units.
  double TextWidth(const std::string& text, double size_px);
  // An 8-bit BGR (or grey) image drawn into `where` (scaled, bilinear).
  void Image(const cv::Mat& image, const cv::Rect2d& where);
  // Clip later drawing to r (nullopt: no clipping).
  void Clip(std::optional<cv::Rect2d> r);
  // Throws Error if the context is in an error state.
  void Check(const std::string& what) const;

 private:
  cairo_t* cr_;
  bool clipping_ = false;
};

// Sets the source colour.
void SetColour(cairo_t* cr, Colour c, double alpha = 1.0);

}  // namespace expcap::viz::internal
