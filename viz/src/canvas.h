// Private: a minimal 2-D drawing surface with two back ends, an OpenCV image (PNG) and SVG text, so
// that plot layout is written once and both outputs look the same. Coordinates are pixels, origin
// top-left, y down.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "expcap/viz/line_plot.h"

namespace expcap::viz::internal {

enum class HAlign { kLeft, kCentre, kRight };
enum class VAlign { kTop, kMiddle, kBaseline };

// Width and cap height in pixels of `text` drawn at cap height `size_px`; both back ends lay out
// text with this (Hershey simplex metrics; SVG's sans-serif is a little narrower).
cv::Size2d TextExtent(const std::string& text, double size_px);

class Canvas {
 public:
  virtual ~Canvas() = default;
  virtual void FillRect(const cv::Rect2d& r, Colour c) = 0;
  virtual void StrokeRect(const cv::Rect2d& r, Colour c, double width) = 0;
  virtual void Line(cv::Point2d a, cv::Point2d b, Colour c, double width, bool dashed) = 0;
  // `series` names the data series in the SVG (data-series attribute); ignored in PNG.
  virtual void Polyline(const std::vector<cv::Point2d>& pts, Colour c, double width,
                        const std::string& series) = 0;
  virtual void FillPolygon(const std::vector<cv::Point2d>& pts, Colour c, double alpha) = 0;
  virtual void Dot(cv::Point2d centre, double radius, Colour c) = 0;
  // Text with its anchor at `at`; `vertical` rotates it 90 degrees counter-clockwise (reads
  // bottom to top), anchored at its centre.
  virtual void Text(const std::string& text, cv::Point2d at, double size_px, Colour c, HAlign h,
                    VAlign v, bool vertical = false) = 0;
  // Clip later drawing to r (nullopt: no clipping).
  virtual void Clip(std::optional<cv::Rect2d> r) = 0;
};

// Draws into a BGR image (antialiased).
class ImageCanvas : public Canvas {
 public:
  explicit ImageCanvas(cv::Mat& image_bgr) : image_(image_bgr) {}
  void FillRect(const cv::Rect2d& r, Colour c) override;
  void StrokeRect(const cv::Rect2d& r, Colour c, double width) override;
  void Line(cv::Point2d a, cv::Point2d b, Colour c, double width, bool dashed) override;
  void Polyline(const std::vector<cv::Point2d>& pts, Colour c, double width,
                const std::string& series) override;
  void FillPolygon(const std::vector<cv::Point2d>& pts, Colour c, double alpha) override;
  void Dot(cv::Point2d centre, double radius, Colour c) override;
  void Text(const std::string& text, cv::Point2d at, double size_px, Colour c, HAlign h,
            VAlign v, bool vertical) override;
  void Clip(std::optional<cv::Rect2d> r) override;

 private:
  cv::Mat Target();          // the clip region of the image (a view), or the whole image
  cv::Point2d Offset() const;
  cv::Mat& image_;
  std::optional<cv::Rect> clip_;
};

// Accumulates an SVG document; Finish() closes and returns it.
class SvgCanvas : public Canvas {
 public:
  SvgCanvas(int width, int height);
  void FillRect(const cv::Rect2d& r, Colour c) override;
  void StrokeRect(const cv::Rect2d& r, Colour c, double width) override;
  void Line(cv::Point2d a, cv::Point2d b, Colour c, double width, bool dashed) override;
  void Polyline(const std::vector<cv::Point2d>& pts, Colour c, double width,
                const std::string& series) override;
  void FillPolygon(const std::vector<cv::Point2d>& pts, Colour c, double alpha) override;
  void Dot(cv::Point2d centre, double radius, Colour c) override;
  void Text(const std::string& text, cv::Point2d at, double size_px, Colour c, HAlign h,
            VAlign v, bool vertical) override;
  void Clip(std::optional<cv::Rect2d> r) override;
  std::string Finish();

 private:
  std::string ClipAttr() const;
  std::string out_;
  int clip_count_ = 0;
  bool clipping_ = false;
};

// XML-escapes text for element content and attribute values.
std::string XmlEscape(const std::string& text);

}  // namespace expcap::viz::internal
