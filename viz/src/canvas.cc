#include "canvas.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace expcap::viz::internal {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
// Sub-pixel precision of OpenCV drawing: coordinates are passed as fixed point with 4 bits.
constexpr int kShift = 4;
constexpr double kFixed = 1 << kShift;

double CapHeightAtScale1() {
  static const double h = [] {
    int baseline = 0;
    return static_cast<double>(cv::getTextSize("H", kFont, 1.0, 1, &baseline).height);
  }();
  return h;
}

int TextThickness(double size_px) { return size_px >= 17.0 ? 2 : 1; }

cv::Point Fixed(cv::Point2d p) {
  return {static_cast<int>(std::lround(p.x * kFixed)), static_cast<int>(std::lround(p.y * kFixed))};
}

int Thickness(double width) { return std::max(1, static_cast<int>(std::lround(width))); }

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", v);
  return buf;
}

}  // namespace

cv::Size2d TextExtent(const std::string& text, double size_px) {
  const double scale = size_px / CapHeightAtScale1();
  int baseline = 0;
  const cv::Size s = cv::getTextSize(text, kFont, scale, TextThickness(size_px), &baseline);
  return {static_cast<double>(s.width), size_px};
}

std::string XmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default:
        // Control characters are not allowed in XML 1.0.
        if (static_cast<unsigned char>(c) >= 0x20 || c == '\t' || c == '\n') out += c;
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// ImageCanvas

cv::Mat ImageCanvas::Target() {
  if (!clip_) return image_;
  return image_(*clip_);
}

cv::Point2d ImageCanvas::Offset() const {
  return clip_ ? cv::Point2d(clip_->x, clip_->y) : cv::Point2d(0, 0);
}

void ImageCanvas::Clip(std::optional<cv::Rect2d> r) {
  if (!r) {
    clip_.reset();
    return;
  }
  cv::Rect ri(static_cast<int>(std::floor(r->x)), static_cast<int>(std::floor(r->y)),
              static_cast<int>(std::ceil(r->width)) + 1, static_cast<int>(std::ceil(r->height)) + 1);
  ri &= cv::Rect(0, 0, image_.cols, image_.rows);
  clip_ = ri;
}

void ImageCanvas::FillRect(const cv::Rect2d& r, Colour c) {
  const cv::Point2d o = Offset();
  cv::Mat t = Target();
  cv::rectangle(t, Fixed(r.tl() - o), Fixed(r.br() - o), c.Bgr(), cv::FILLED, cv::LINE_8, kShift);
}

void ImageCanvas::StrokeRect(const cv::Rect2d& r, Colour c, double width) {
  const cv::Point2d o = Offset();
  cv::Mat t = Target();
  cv::rectangle(t, Fixed(r.tl() - o), Fixed(r.br() - o), c.Bgr(), Thickness(width), cv::LINE_AA,
                kShift);
}

void ImageCanvas::Line(cv::Point2d a, cv::Point2d b, Colour c, double width, bool dashed) {
  const cv::Point2d o = Offset();
  cv::Mat t = Target();
  if (!dashed) {
    cv::line(t, Fixed(a - o), Fixed(b - o), c.Bgr(), Thickness(width), cv::LINE_AA, kShift);
    return;
  }
  const double len = cv::norm(b - a);
  constexpr double kDash = 8.0, kGap = 5.0;
  if (len <= 0) return;
  const cv::Point2d dir = (b - a) * (1.0 / len);
  for (double s = 0; s < len; s += kDash + kGap) {
    const double e = std::min(len, s + kDash);
    cv::line(t, Fixed(a + dir * s - o), Fixed(a + dir * e - o), c.Bgr(), Thickness(width),
             cv::LINE_AA, kShift);
  }
}

void ImageCanvas::Polyline(const std::vector<cv::Point2d>& pts, Colour c, double width,
                           const std::string&) {
  if (pts.size() < 2) return;
  const cv::Point2d o = Offset();
  std::vector<cv::Point> fixed;
  fixed.reserve(pts.size());
  for (const auto& p : pts) fixed.push_back(Fixed(p - o));
  cv::Mat t = Target();
  cv::polylines(t, std::vector<std::vector<cv::Point>>{fixed}, false, c.Bgr(), Thickness(width),
                cv::LINE_AA, kShift);
}

void ImageCanvas::FillPolygon(const std::vector<cv::Point2d>& pts, Colour c, double alpha) {
  if (pts.size() < 3) return;
  const cv::Point2d o = Offset();
  std::vector<cv::Point> fixed;
  for (const auto& p : pts) fixed.push_back(Fixed(p - o));
  cv::Mat t = Target();
  // Blend only within the polygon's bounding box: many small bands stay cheap.
  cv::Rect box = cv::boundingRect(fixed);
  box = cv::Rect(box.x / static_cast<int>(kFixed) - 2, box.y / static_cast<int>(kFixed) - 2,
                 box.width / static_cast<int>(kFixed) + 5, box.height / static_cast<int>(kFixed) + 5) &
        cv::Rect(0, 0, t.cols, t.rows);
  if (box.empty()) return;
  for (auto& p : fixed) p -= cv::Point(box.x, box.y) * static_cast<int>(kFixed);
  cv::Mat region = t(box);
  cv::Mat overlay = region.clone();
  cv::fillPoly(overlay, std::vector<std::vector<cv::Point>>{fixed}, c.Bgr(), cv::LINE_AA, kShift);
  cv::addWeighted(overlay, alpha, region, 1.0 - alpha, 0.0, region);
}

void ImageCanvas::Dot(cv::Point2d centre, double radius, Colour c) {
  const cv::Point2d o = Offset();
  cv::Mat t = Target();
  cv::circle(t, Fixed(centre - o), static_cast<int>(std::lround(radius * kFixed)), c.Bgr(),
             cv::FILLED, cv::LINE_AA, kShift);
}

void ImageCanvas::Text(const std::string& text, cv::Point2d at, double size_px, Colour c,
                       HAlign h, VAlign v, bool vertical) {
  if (text.empty()) return;
  const double scale = size_px / CapHeightAtScale1();
  const int thick = TextThickness(size_px);
  int baseline = 0;
  const cv::Size s = cv::getTextSize(text, kFont, scale, thick, &baseline);
  cv::Mat t = Target();
  const cv::Point2d o = Offset();
  if (!vertical) {
    double x = at.x - o.x;
    if (h == HAlign::kCentre) x -= s.width / 2.0;
    if (h == HAlign::kRight) x -= s.width;
    double y = at.y - o.y;
    if (v == VAlign::kTop) y += s.height;
    if (v == VAlign::kMiddle) y += s.height / 2.0;
    cv::putText(t, text, cv::Point(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y))),
                kFont, scale, c.Bgr(), thick, cv::LINE_AA);
    return;
  }
  // Vertical: draw into a mask, rotate it, then blend the colour through the mask.
  cv::Mat mask(s.height + baseline + 4, s.width + 4, CV_8UC1, cv::Scalar(0));
  cv::putText(mask, text, cv::Point(2, s.height + 2), kFont, scale, cv::Scalar(255), thick,
              cv::LINE_AA);
  cv::Mat rotated;
  cv::rotate(mask, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  const int x0 = static_cast<int>(std::lround(at.x - o.x - rotated.cols / 2.0));
  const int y0 = static_cast<int>(std::lround(at.y - o.y - rotated.rows / 2.0));
  const cv::Rect dst = cv::Rect(x0, y0, rotated.cols, rotated.rows) & cv::Rect(0, 0, t.cols, t.rows);
  if (dst.empty()) return;
  const cv::Rect src(dst.x - x0, dst.y - y0, dst.width, dst.height);
  cv::Mat region = t(dst);
  const cv::Mat m = rotated(src);
  const cv::Vec3b colour(c.b, c.g, c.r);
  for (int yy = 0; yy < region.rows; ++yy) {
    for (int xx = 0; xx < region.cols; ++xx) {
      const double a = m.at<uint8_t>(yy, xx) / 255.0;
      if (a <= 0) continue;
      cv::Vec3b& px = region.at<cv::Vec3b>(yy, xx);
      for (int ch = 0; ch < 3; ++ch) {
        px[ch] = cv::saturate_cast<uint8_t>(px[ch] * (1 - a) + colour[ch] * a);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// SvgCanvas

SvgCanvas::SvgCanvas(int width, int height) {
  out_ = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" "
         "width=\"" + std::to_string(width) + "\" height=\"" + std::to_string(height) +
         "\" viewBox=\"0 0 " + std::to_string(width) + " " + std::to_string(height) +
         "\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\">\n";
}

void SvgCanvas::Clip(std::optional<cv::Rect2d> r) {
  if (clipping_) out_ += "</g>\n";
  clipping_ = false;
  if (!r) return;
  const std::string id = "clip" + std::to_string(clip_count_++);
  out_ += "<defs><clipPath id=\"" + id + "\"><rect x=\"" + Num(r->x) + "\" y=\"" + Num(r->y) +
          "\" width=\"" + Num(r->width) + "\" height=\"" + Num(r->height) +
          "\"/></clipPath></defs>\n<g clip-path=\"url(#" + id + ")\">\n";
  clipping_ = true;
}

void SvgCanvas::FillRect(const cv::Rect2d& r, Colour c) {
  out_ += "<rect x=\"" + Num(r.x) + "\" y=\"" + Num(r.y) + "\" width=\"" + Num(r.width) +
          "\" height=\"" + Num(r.height) + "\" fill=\"" + c.Hex() + "\"/>\n";
}

void SvgCanvas::StrokeRect(const cv::Rect2d& r, Colour c, double width) {
  out_ += "<rect x=\"" + Num(r.x) + "\" y=\"" + Num(r.y) + "\" width=\"" + Num(r.width) +
          "\" height=\"" + Num(r.height) + "\" fill=\"none\" stroke=\"" + c.Hex() +
          "\" stroke-width=\"" + Num(width) + "\"/>\n";
}

void SvgCanvas::Line(cv::Point2d a, cv::Point2d b, Colour c, double width, bool dashed) {
  out_ += "<line x1=\"" + Num(a.x) + "\" y1=\"" + Num(a.y) + "\" x2=\"" + Num(b.x) + "\" y2=\"" +
          Num(b.y) + "\" stroke=\"" + c.Hex() + "\" stroke-width=\"" + Num(width) + "\"" +
          (dashed ? " stroke-dasharray=\"8 5\"" : "") + "/>\n";
}

void SvgCanvas::Polyline(const std::vector<cv::Point2d>& pts, Colour c, double width,
                         const std::string& series) {
  if (pts.size() < 2) return;
  out_ += "<polyline data-series=\"" + XmlEscape(series) + "\" fill=\"none\" stroke=\"" + c.Hex() +
          "\" stroke-width=\"" + Num(width) + "\" stroke-linejoin=\"round\" points=\"";
  for (size_t i = 0; i < pts.size(); ++i) {
    if (i) out_ += ' ';
    out_ += Num(pts[i].x) + "," + Num(pts[i].y);
  }
  out_ += "\"/>\n";
}

void SvgCanvas::FillPolygon(const std::vector<cv::Point2d>& pts, Colour c, double alpha) {
  if (pts.size() < 3) return;
  out_ += "<polygon fill=\"" + c.Hex() + "\" fill-opacity=\"" + Num(alpha) + "\" points=\"";
  for (size_t i = 0; i < pts.size(); ++i) {
    if (i) out_ += ' ';
    out_ += Num(pts[i].x) + "," + Num(pts[i].y);
  }
  out_ += "\"/>\n";
}

void SvgCanvas::Dot(cv::Point2d centre, double radius, Colour c) {
  out_ += "<circle cx=\"" + Num(centre.x) + "\" cy=\"" + Num(centre.y) + "\" r=\"" + Num(radius) +
          "\" fill=\"" + c.Hex() + "\"/>\n";
}

void SvgCanvas::Text(const std::string& text, cv::Point2d at, double size_px, Colour c, HAlign h,
                     VAlign v, bool vertical) {
  if (text.empty()) return;
  // A sans-serif cap height is about 0.72 em.
  const double font_size = size_px / 0.72;
  const char* anchor = h == HAlign::kLeft ? "start" : h == HAlign::kCentre ? "middle" : "end";
  const std::string weight = size_px >= 17.0 ? " font-weight=\"bold\"" : "";
  if (vertical) {
    out_ += "<text transform=\"translate(" + Num(at.x) + "," + Num(at.y) +
            ") rotate(-90)\" x=\"0\" y=\"" + Num(size_px / 2.0) + "\" text-anchor=\"middle\" font-size=\"" +
            Num(font_size) + "\" fill=\"" + c.Hex() + "\"" + weight + ">" + XmlEscape(text) +
            "</text>\n";
    return;
  }
  double y = at.y;
  if (v == VAlign::kTop) y += size_px;
  if (v == VAlign::kMiddle) y += size_px / 2.0;
  out_ += "<text x=\"" + Num(at.x) + "\" y=\"" + Num(y) + "\" text-anchor=\"" + anchor +
          "\" font-size=\"" + Num(font_size) + "\" fill=\"" + c.Hex() + "\"" + weight + ">" +
          XmlEscape(text) + "</text>\n";
}

std::string SvgCanvas::Finish() {
  Clip(std::nullopt);
  return out_ + "</svg>\n";
}

}  // namespace expcap::viz::internal
