// Drawing of a person's neutral head texture, eyeballs and mouth cavity, and of the background.
// All sizes are in units of the mean-face IOD (`u` texture pixels), so faces look the same at any
// resolution. Block matching needs texture at several scales: skin carries multi-scale noise,
// pores and freckles; brows are drawn hair by hair; lips have vertical lines; irises radial streaks.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "geometry.h"
#include "render.h"

namespace expcap::samples::internal {
namespace {

using landmarks::Part;
using landmarks::Shape;

constexpr int kShift = 4;  // sub-pixel bits for OpenCV drawing
constexpr double kShiftScale = 1 << kShift;

std::vector<cv::Point> Fixed(const std::vector<cv::Point2d>& pts) {
  std::vector<cv::Point> out;
  out.reserve(pts.size());
  for (const auto& p : pts) {
    out.emplace_back(cvRound(p.x * kShiftScale), cvRound(p.y * kShiftScale));
  }
  return out;
}

cv::Mat1f Blur(cv::Mat1f m, double sigma) {
  if (sigma > 0.3) cv::GaussianBlur(m, m, cv::Size(), sigma);
  return m;
}

cv::Mat1f ToFloat(const cv::Mat1b& m8, double sigma) {
  cv::Mat1f m;
  m8.convertTo(m, CV_32F, 1.0 / 255.0);
  return Blur(m, sigma);
}

cv::Mat1f PolyMask(cv::Size size, const std::vector<std::vector<cv::Point2d>>& polys,
                   double sigma) {
  cv::Mat1b m(size, uchar{0});
  std::vector<std::vector<cv::Point>> fixed;
  for (const auto& p : polys) fixed.push_back(Fixed(p));
  cv::fillPoly(m, fixed, cv::Scalar(255), cv::LINE_AA, kShift);
  return ToFloat(m, sigma);
}

cv::Mat1f LineMask(cv::Size size, const std::vector<cv::Point2d>& pts, double thickness,
                   bool closed, double sigma) {
  cv::Mat1b m(size, uchar{0});
  std::vector<std::vector<cv::Point>> fixed = {Fixed(pts)};
  cv::polylines(m, fixed, closed, cv::Scalar(255), std::max(1, cvRound(thickness)), cv::LINE_AA,
                kShift);
  return ToFloat(m, sigma);
}

cv::Mat1f EllipseMask(cv::Size size, cv::Point2d c, cv::Size2d axes, double angle_deg,
                      double sigma) {
  cv::Mat1b m(size, uchar{0});
  cv::ellipse(m, cv::Point(cvRound(c.x * kShiftScale), cvRound(c.y * kShiftScale)),
              cv::Size(cvRound(axes.width * kShiftScale), cvRound(axes.height * kShiftScale)),
              angle_deg, 0, 360, cv::Scalar(255), cv::FILLED, cv::LINE_AA, kShift);
  return ToFloat(m, sigma);
}

// img = img * (1 - m*o) + colour * m*o
void Blend(cv::Mat3f& img, const cv::Mat1f& m, cv::Vec3f colour, double opacity) {
  for (int y = 0; y < img.rows; ++y) {
    cv::Vec3f* row = img.ptr<cv::Vec3f>(y);
    const float* mr = m.ptr<float>(y);
    for (int x = 0; x < img.cols; ++x) {
      const float a = static_cast<float>(mr[x] * opacity);
      if (a > 0) row[x] = row[x] * (1.0f - a) + colour * a;
    }
  }
}

// img *= 1 + (factor - 1) * m: shading (factor < 1 darkens).
void Shade(cv::Mat3f& img, const cv::Mat1f& m, double factor) {
  for (int y = 0; y < img.rows; ++y) {
    cv::Vec3f* row = img.ptr<cv::Vec3f>(y);
    const float* mr = m.ptr<float>(y);
    for (int x = 0; x < img.cols; ++x) {
      if (mr[x] > 0) row[x] *= static_cast<float>(1.0 + (factor - 1.0) * mr[x]);
    }
  }
}

// Zero-mean noise of unit-ish amplitude with features about `cell` pixels across.
cv::Mat1f Noise(cv::Size size, double cell, cv::RNG& rng, double stretch_y = 1.0) {
  const int w = std::max(2, cvRound(size.width / cell) + 2);
  const int h = std::max(2, cvRound(size.height / (cell * stretch_y)) + 2);
  cv::Mat1f small(h, w);
  rng.fill(small, cv::RNG::NORMAL, 0.0, 1.0);
  cv::Mat1f big;
  cv::resize(small, big, size, 0, 0, cell < 1.5 ? cv::INTER_NEAREST : cv::INTER_CUBIC);
  return big;
}

cv::Vec3f F(cv::Vec3b c) { return {static_cast<float>(c[0]), static_cast<float>(c[1]),
                                   static_cast<float>(c[2])}; }

std::vector<cv::Point2d> Sorted(const Shape& s, const TextureFrame& tf, std::vector<int> idx) {
  std::sort(idx.begin(), idx.end(), [&](int a, int b) { return s[a].x() < s[b].x(); });
  std::vector<cv::Point2d> out;
  for (int i : idx) out.push_back(tf.FromFace(s[i]));
  return out;
}

std::vector<cv::Point2d> Offset(std::vector<cv::Point2d> pts, cv::Point2d d) {
  for (auto& p : pts) p += d;
  return pts;
}

struct EyeGeom {
  std::vector<cv::Point2d> outline;     // closed, smooth
  std::vector<cv::Point2d> upper, lower;  // corner to corner, left to right, smooth
  cv::Point2d centre;
  double width = 0;
};

EyeGeom EyeGeometry(const Shape& s, const TextureFrame& tf, Part part) {
  EyeGeom g;
  std::vector<cv::Point2d> contour;
  std::vector<int> up, low;
  for (int i : landmarks::PartPoints(part)) {
    contour.push_back(tf.FromFace(s[i]));
    if (!NameHas(i, "lower")) up.push_back(i);
    if (!NameHas(i, "upper")) low.push_back(i);
  }
  g.outline = CatmullRom(contour, 8, true);
  g.upper = CatmullRom(Sorted(s, tf, up), 8, false);
  g.lower = CatmullRom(Sorted(s, tf, low), 8, false);
  g.centre = tf.FromFace(s.MeanOf(landmarks::PartPoints(part)));
  g.width = cv::norm(g.upper.back() - g.upper.front());
  return g;
}

}  // namespace

PersonImages RenderPersonImages(const Person& person, const TextureFrame& tf) {
  const Shape& s = person.neutral_in_face;
  const Appearance& look = person.look;
  const double u = tf.unit;            // texture pixels per mean IOD
  const double px = u / 100.0;         // one "pixel" of a 100-px-IOD face
  const cv::Size size = tf.size;
  cv::RNG rng(MixSeed(person.seed, 0xA11CE000ULL + static_cast<uint64_t>(person.id)));
  auto P = [&](int i) { return tf.FromFace(s[i]); };
  auto At = [&](double x_u, double y_u) {  // face frame in mean-IOD units -> texture
    return cv::Point2d(tf.offset.x + x_u * u, tf.offset.y + y_u * u);
  };

  // --- Regions ------------------------------------------------------------------------------
  const auto jaw_idx = landmarks::PartPoints(Part::kJaw);
  std::vector<cv::Point2d> jaw;
  for (int i : jaw_idx) jaw.push_back(P(i));
  const cv::Point2d jaw_l = jaw.front(), jaw_r = jaw.back();
  const double jaw_half = 0.5 * (jaw_r.x - jaw_l.x);
  const double jaw_top_y = 0.5 * (jaw_l.y + jaw_r.y);
  const double drawn_hairline_u = rng.uniform(0.72, 0.92);
  // Forehead height above the eyes, IOD.
  const double hairline_u = look.forehead_height > 0 ? look.forehead_height : drawn_hairline_u;
  // Face outline: the jaw, then a forehead arc that runs under the hair.
  std::vector<cv::Point2d> face_outline = CatmullRom(jaw, 4, false);
  for (int k = 1; k < 24; ++k) {
    const double a = std::numbers::pi * k / 24.0;  // from image-right over the top to left
    face_outline.emplace_back(tf.offset.x + jaw_half * std::cos(a),
                              jaw_top_y - (jaw_top_y - tf.offset.y + 1.25 * u) * std::sin(a));
  }
  const cv::Mat1f face_mask = PolyMask(size, {face_outline}, 0.7 * px);
  const double ear_y = jaw_top_y + 0.16 * u;
  cv::Mat1f ears = EllipseMask(size, {jaw_l.x - 0.02 * u, ear_y}, {0.09 * u, 0.19 * u}, 8, px);
  ears = cv::max(ears, EllipseMask(size, {jaw_r.x + 0.02 * u, ear_y}, {0.09 * u, 0.19 * u}, -8,
                                   px));
  const double neck_w = jaw_half / (0.83 * u);
  std::vector<cv::Point2d> neck = {At(-0.40 * neck_w, 0.6), At(0.40 * neck_w, 0.6),
                                   At(0.43 * neck_w, 1.65), At(0.75, 2.0),  At(1.9, 2.25),
                                   At(2.3, 3.3), At(-2.3, 3.3), At(-1.9, 2.25), At(-0.75, 2.0),
                                   At(-0.43 * neck_w, 1.65)};
  neck = CatmullRom(neck, 6, true);
  const cv::Mat1f neck_mask = PolyMask(size, {neck}, 0.8 * px);
  std::vector<cv::Point2d> shirt = {At(-2.3, 3.3), At(-2.0, 2.3), At(-0.9, 2.08),
                                    At(-0.38, 2.12), At(0, 2.45), At(0.38, 2.12),
                                    At(0.9, 2.08), At(2.0, 2.3), At(2.3, 3.3)};
  const cv::Mat1f shirt_mask = PolyMask(size, {CatmullRom(shirt, 5, true)}, 0.8 * px);
  // Hair: a cap over the top, side locks down to a person-dependent length, never over the
  // visible forehead or the face below the temples (so jaw points stay on skin).
  const double hair_bottom_u = 0.1 + 0.5 * (look.hair_length - 0.5);
  const double volume = rng.uniform(0.9, 1.15);  // how full the hair is on top and at the sides
  cv::Mat1f hair = EllipseMask(size, At(0, -0.38 - 0.1 * (volume - 1.0)),
                               {jaw_half + 0.17 * u * volume, 1.13 * u * volume}, 0, 0);
  for (double side : {-1.0, 1.0}) {
    const double cx = side * (jaw_half / u + 0.07);
    const double top = -0.4, bottom = hair_bottom_u;
    hair = cv::max(hair, EllipseMask(size, At(cx, 0.5 * (top + bottom)),
                                     {0.15 * u, 0.5 * (bottom - top) * u}, side * 4, 0));
  }
  {
    const double fx = 0.82 * jaw_half;
    cv::Mat1f visible = EllipseMask(size, At(0, 0.3), {fx, (0.3 + hairline_u) * u}, 0, 0);
    cv::Mat1b lower(size, uchar{0});
    cv::fillPoly(lower, std::vector<std::vector<cv::Point>>{Fixed(face_outline)},
                 cv::Scalar(255), cv::LINE_AA, kShift);
    lower(cv::Rect(0, 0, size.width, std::clamp(cvRound(At(0, -0.12).y), 0, size.height)))
        .setTo(0);
    visible = cv::max(visible, ToFloat(lower, 0));
    cv::Mat1f diff = hair - visible;
    hair = cv::max(diff, 0.0);
    hair = Blur(hair, 1.6 * px);
  }

  // --- Skin ---------------------------------------------------------------------------------
  cv::Mat3f img(size, F(look.skin));
  {
    const double r = look.skin_roughness;
    const cv::Mat1f n64 = Noise(size, 0.6 * u, rng), n24 = Noise(size, 0.22 * u, rng);
    const cv::Mat1f n8 = Noise(size, 8 * px, rng), n3 = Noise(size, 3 * px, rng);
    const cv::Mat1f n1 = Noise(size, 1.2 * px, rng), red = Noise(size, 0.15 * u, rng);
    for (int y = 0; y < size.height; ++y) {
      cv::Vec3f* row = img.ptr<cv::Vec3f>(y);
      for (int x = 0; x < size.width; ++x) {
        const float lum = static_cast<float>(
            1.0 + r * (0.02 * n64(y, x) + 0.018 * n24(y, x) + 0.025 * n8(y, x) +
                       0.025 * n3(y, x) + 0.015 * n1(y, x)));
        const float blotch = static_cast<float>(0.012 * r * red(y, x));
        row[x] = cv::Vec3f(row[x][0] * (lum - blotch), row[x][1] * (lum - blotch),
                           row[x][2] * (lum + 0.5f * blotch));
      }
    }
  }
  // Pores and freckles: small dots, the fine texture block matching locks onto.
  {
    cv::Mat1b pores(size, uchar{0}), freckles(size, uchar{0});
    const int n_pores = static_cast<int>(size.area() / (28.0 * px * px));
    for (int k = 0; k < n_pores; ++k) {
      const cv::Point2d c(rng.uniform(0.0, 1.0 * size.width), rng.uniform(0.0, 1.0 * size.height));
      const double rad = rng.uniform(0.4, 1.1) * px;
      cv::circle(pores, cv::Point(cvRound(c.x * kShiftScale), cvRound(c.y * kShiftScale)),
                 std::max(1, cvRound(rad * kShiftScale)), cv::Scalar(rng.uniform(90, 255)),
                 cv::FILLED, cv::LINE_AA, kShift);
    }
    Blend(img, ToFloat(pores, 0.3 * px), F(look.skin) * 0.7f, 0.3);
    const int n_freckles = static_cast<int>(look.freckles * 350);
    for (int k = 0; k < n_freckles; ++k) {
      const cv::Point2d c = At(rng.gaussian(0.45), 0.38 + rng.gaussian(0.22));
      const double rad = rng.uniform(0.8, 2.4) * px;
      cv::circle(freckles, cv::Point(cvRound(c.x * kShiftScale), cvRound(c.y * kShiftScale)),
                 std::max(1, cvRound(rad * kShiftScale)), cv::Scalar(rng.uniform(100, 255)),
                 cv::FILLED, cv::LINE_AA, kShift);
    }
    for (int k = 0; k < 2; ++k) {  // moles
      const cv::Point2d c = At(rng.uniform(-0.6, 0.6), rng.uniform(0.2, 1.1));
      cv::circle(freckles, cv::Point(cvRound(c.x * kShiftScale), cvRound(c.y * kShiftScale)),
                 cvRound(rng.uniform(1.2, 2.2) * px * kShiftScale), cv::Scalar(255), cv::FILLED,
                 cv::LINE_AA, kShift);
    }
    Blend(img, ToFloat(freckles, 0.5 * px), cv::Vec3f(45, 70, 120) * 0.9f, 0.45);
  }
  // Cheek colour.
  for (double side : {-1.0, 1.0}) {
    Blend(img, EllipseMask(size, At(side * 0.42, 0.45), {0.18 * u, 0.12 * u}, 0, 0.07 * u),
          F(look.lips), 0.18);
  }
  Shade(img, ears, 0.97);

  // --- Eyes (the neutral lids; eyeballs come per frame) --------------------------------------
  for (Part part : {Part::kEyeLeft, Part::kEyeRight}) {
    const EyeGeom g = EyeGeometry(s, tf, part);
    Shade(img, EllipseMask(size, g.centre + cv::Point2d(0, -0.05 * u), {0.2 * u, 0.13 * u}, 0,
                           0.06 * u), 0.86);  // eye socket
    const auto crease = Offset(g.upper, {0, -0.05 * u});
    std::vector<cv::Point2d> lid = g.upper;
    lid.insert(lid.end(), crease.rbegin(), crease.rend());
    Shade(img, PolyMask(size, {lid}, px), 0.9);
    Shade(img, LineMask(size, crease, 1.2 * px, false, 0.8 * px), 0.72);
    Shade(img, LineMask(size, Offset(g.lower, {0, 0.025 * u}), 1.5 * px, false, 1.5 * px), 0.88);
    Blend(img, PolyMask(size, {g.outline}, 0), F(look.skin) * 0.45f, 1.0);
  }

  // --- Brows --------------------------------------------------------------------------------
  for (Part part : {Part::kBrowLeft, Part::kBrowRight}) {
    std::vector<int> idx(landmarks::PartPoints(part).begin(), landmarks::PartPoints(part).end());
    // Inner end first.
    std::sort(idx.begin(), idx.end(), [&](int a, int b) {
      return std::abs(s[a].x()) < std::abs(s[b].x());
    });
    std::vector<cv::Point2d> ctrl;
    for (int i : idx) ctrl.push_back(P(i));
    const std::vector<cv::Point2d> curve = CatmullRom(ctrl, 10, false);
    const int n = static_cast<int>(curve.size());
    std::vector<cv::Point2d> top, bottom;
    std::vector<cv::Point2d> normals(static_cast<size_t>(n)), tangents(static_cast<size_t>(n));
    std::vector<double> thick(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) {
      const cv::Point2d a = curve[static_cast<size_t>(std::max(0, k - 1))];
      const cv::Point2d b = curve[static_cast<size_t>(std::min(n - 1, k + 1))];
      cv::Point2d t = b - a;
      t *= 1.0 / std::max(1e-9, cv::norm(t));
      cv::Point2d nn(-t.y, t.x);
      if (nn.y < 0) nn = -nn;  // towards the eye
      const double f = static_cast<double>(k) / (n - 1);  // 0 inner .. 1 outer
      const double th = (0.075 - 0.05 * f) * u * look.brow_thickness;
      normals[static_cast<size_t>(k)] = nn;
      tangents[static_cast<size_t>(k)] = t;
      thick[static_cast<size_t>(k)] = th;
      top.push_back(curve[static_cast<size_t>(k)] - nn * (0.2 * th));
      bottom.push_back(curve[static_cast<size_t>(k)] + nn * (0.8 * th));
    }
    std::vector<cv::Point2d> band = top;
    band.insert(band.end(), bottom.rbegin(), bottom.rend());
    Blend(img, PolyMask(size, {band}, 1.2 * px), F(look.brow), 0.5);
    cv::Mat1b hairs_dark(size, uchar{0}), hairs_light(size, uchar{0});
    const int n_hairs = static_cast<int>(160 * look.brow_thickness);
    for (int h = 0; h < n_hairs; ++h) {
      const int k = rng.uniform(0, n);
      const auto sk = static_cast<size_t>(k);
      const double f = static_cast<double>(k) / (n - 1);
      const cv::Point2d start =
          curve[sk] + normals[sk] * (rng.uniform(-0.1, 0.85) * thick[sk]);
      // Hairs grow outwards along the brow, steeply upwards at its inner end.
      const double angle = (1.0 - f) * 1.1 + 0.25 + rng.gaussian(0.15);
      const cv::Point2d dir = tangents[sk] * std::cos(angle) - normals[sk] * std::sin(angle);
      const cv::Point2d end = start + dir * (rng.uniform(0.035, 0.07) * u);
      cv::Mat1b& target = (h % 3 == 0) ? hairs_light : hairs_dark;
      cv::line(target, cv::Point(cvRound(start.x * kShiftScale), cvRound(start.y * kShiftScale)),
               cv::Point(cvRound(end.x * kShiftScale), cvRound(end.y * kShiftScale)),
               cv::Scalar(255), std::max(1, cvRound(0.9 * px)), cv::LINE_AA, kShift);
    }
    Blend(img, ToFloat(hairs_dark, 0), F(look.brow) * 0.6f, 0.75);
    Blend(img, ToFloat(hairs_light, 0), F(look.brow) * 1.3f, 0.5);
  }

  // --- Nose ---------------------------------------------------------------------------------
  {
    std::vector<int> wings, bases;
    int tip = -1, bridge_top = -1, bridge_low = -1;
    for (int i : landmarks::PartPoints(Part::kNose)) {
      if (NameHas(i, "wing")) wings.push_back(i);
      if (NameHas(i, "base")) bases.push_back(i);
      if (NameHas(i, "tip")) tip = i;
      if (NameHas(i, "bridge_top")) bridge_top = i;
      if (NameHas(i, "bridge_lower")) bridge_low = i;
    }
    const cv::Point2d bottom = P(landmarks::kNoseBottom);
    for (int w : wings) {
      const cv::Point2d wing = P(w);
      const double out = wing.x < bottom.x ? -1.0 : 1.0;
      // Nostril between the wing and the bottom of the nose, a little above the base line.
      const cv::Point2d c = 0.45 * wing + 0.55 * bottom + cv::Point2d(0, -0.018 * u);
      Blend(img, EllipseMask(size, c, {0.05 * u, 0.021 * u}, out * 18, 0.8 * px),
            F(look.skin) * 0.2f, 0.9);
      // Crease around the wing.
      const std::vector<cv::Point2d> crease = CatmullRom(
          {wing + cv::Point2d(-out * 0.005 * u, -0.08 * u),
           wing + cv::Point2d(out * 0.018 * u, -0.03 * u), wing,
           wing + cv::Point2d(-out * 0.035 * u, 0.022 * u)},
          6, false);
      Shade(img, LineMask(size, crease, 1.6 * px, false, 1.2 * px), 0.75);
      Shade(img, EllipseMask(size, wing + cv::Point2d(-out * 0.03 * u, -0.01 * u),
                             {0.035 * u, 0.03 * u}, 0, 0.02 * u), out > 0 ? 0.9 : 1.05);
    }
    if (tip >= 0) {
      Shade(img, EllipseMask(size, P(tip) + cv::Point2d(-0.01 * u, -0.02 * u),
                             {0.045 * u, 0.035 * u}, 0, 0.02 * u), 1.12);
    }
    if (bridge_top >= 0 && bridge_low >= 0) {
      // The side away from the light (image right) is darker; the ridge catches light.
      Shade(img, LineMask(size, {P(bridge_top) + cv::Point2d(0.07 * u, 0.05 * u),
                                 P(bridge_low) + cv::Point2d(0.075 * u, 0.1 * u)},
                          0.05 * u, false, 0.03 * u), 0.88);
      Shade(img, LineMask(size, {P(bridge_top) + cv::Point2d(0, 0.08 * u),
                                 P(tip) + cv::Point2d(0, -0.05 * u)},
                          0.025 * u, false, 0.02 * u), 1.07);
    }
    // Philtrum groove.
    const cv::Point2d lip_top = P(landmarks::kUpperLipTop);
    Shade(img, LineMask(size, {bottom + cv::Point2d(0, 0.03 * u), lip_top + cv::Point2d(0, -0.02 * u)},
                        0.035 * u, false, 0.015 * u), 0.93);
  }

  // --- Mouth --------------------------------------------------------------------------------
  {
    const InnerLipLayout layout = MakeInnerLipLayout(s);
    const std::vector<Eigen::Vector2d> inner = InnerLipPoints(layout, s, s);
    const auto mouth_idx = landmarks::PartPoints(Part::kMouth);
    std::vector<cv::Point2d> outer;
    for (int i : mouth_idx) outer.push_back(P(i));
    const std::vector<cv::Point2d> outline = CatmullRom(outer, 6, true);
    std::vector<cv::Point2d> line = {P(landmarks::kMouthCornerLeft)};
    for (size_t j = 0; j < layout.upper.size(); ++j) line.push_back(tf.FromFace(inner[j]));
    line.push_back(P(landmarks::kMouthCornerRight));
    line = CatmullRom(line, 6, false);
    std::vector<int> upper_idx;
    for (int i : mouth_idx) {
      if (!NameHas(i, "lower")) upper_idx.push_back(i);
    }
    std::vector<cv::Point2d> upper = CatmullRom(Sorted(s, tf, upper_idx), 6, false);
    upper.insert(upper.end(), line.rbegin(), line.rend());
    const cv::Mat1f lips = PolyMask(size, {outline}, 0.8 * px);
    Blend(img, lips, F(look.lips), 0.85);
    cv::Mat1b strokes(size, uchar{0});
    const cv::Rect box = cv::boundingRect(Fixed(outline));
    for (int k = 0; k < 140; ++k) {
      const double x = box.x / kShiftScale + rng.uniform(0.0, box.width / kShiftScale);
      const double y = box.y / kShiftScale + rng.uniform(0.0, box.height / kShiftScale);
      const double len = rng.uniform(0.015, 0.04) * u;
      cv::line(strokes, cv::Point(cvRound(x * kShiftScale), cvRound(y * kShiftScale)),
               cv::Point(cvRound((x + rng.gaussian(0.2) * len) * kShiftScale),
                         cvRound((y + len) * kShiftScale)),
               cv::Scalar(255), 1, cv::LINE_AA, kShift);
    }
    cv::Mat1f stroke_mask = ToFloat(strokes, 0);
    stroke_mask = stroke_mask.mul(lips);
    Blend(img, stroke_mask, F(look.lips) * 0.6f, 0.45);
    Shade(img, PolyMask(size, {upper}, px), 0.86);  // upper lip faces down, away from the light
    const cv::Point2d low = P(landmarks::kLowerLipBottom);
    Shade(img, EllipseMask(size, 0.55 * low + 0.45 * line[line.size() / 2] + cv::Point2d(-0.03 * u, 0),
                           {0.09 * u, 0.025 * u}, 0, 0.02 * u), 1.12);
    Shade(img, EllipseMask(size, low + cv::Point2d(0, 0.05 * u), {0.14 * u, 0.04 * u}, 0,
                           0.03 * u), 0.85);  // shadow under the lower lip
    Blend(img, LineMask(size, line, 1.6 * px, false, 0.5 * px), F(look.lips) * 0.35f, 0.9);
  }

  // --- Lighting of the head: a lit ellipsoid, light from the upper left ----------------------
  {
    const cv::Vec3d light = cv::normalize(cv::Vec3d(-0.35, -0.45, 0.82));
    const double cy = 0.35, rx = 0.95 * jaw_half / (0.83 * u), ry = 1.3;
    for (int y = 0; y < size.height; ++y) {
      cv::Vec3f* row = img.ptr<cv::Vec3f>(y);
      for (int x = 0; x < size.width; ++x) {
        double qx = (x - tf.offset.x) / u / rx, qy = ((y - tf.offset.y) / u - cy) / ry;
        const double r2 = qx * qx + qy * qy;
        double nz = 0;
        if (r2 < 1) {
          nz = std::sqrt(1 - r2);
        } else {
          qx /= std::sqrt(r2);
          qy /= std::sqrt(r2);
        }
        const double lambert = std::max(0.0, qx * light[0] + qy * light[1] + nz * light[2]);
        row[x] *= static_cast<float>(0.58 + 0.5 * lambert);
      }
    }
    // Shadow under the jaw on the neck.
    std::vector<cv::Point2d> under;
    for (size_t k = 3; k + 3 < jaw.size(); ++k) under.push_back(jaw[k] + cv::Point2d(0, 0.02 * u));
    for (size_t k = jaw.size() - 4; k >= 3; --k) under.push_back(jaw[k] + cv::Point2d(0, 0.22 * u));
    cv::Mat1f neck_diff = neck_mask - face_mask;
    cv::Mat1f neck_only = cv::max(neck_diff, 0.0);
    Shade(img, Blur(PolyMask(size, {under}, 0).mul(neck_only), 0.06 * u), 0.6);
    Shade(img, neck_only, 0.85);
  }

  // --- Hair and shirt -----------------------------------------------------------------------
  {
    const cv::Mat1f streak = Noise(size, 1.8 * px, rng, 14.0);
    const cv::Mat1f clump = Noise(size, 0.12 * u, rng, 3.0);
    cv::Mat3f hair_img(size);
    const cv::Vec3f base = F(look.hair);
    for (int y = 0; y < size.height; ++y) {
      for (int x = 0; x < size.width; ++x) {
        const double qx = (x - tf.offset.x) / u, qy = (y - tf.offset.y) / u + 0.35;
        const double lit = std::clamp(0.95 - 0.28 * qx - 0.2 * qy, 0.55, 1.25);
        const double f = lit * (1.0 + 0.22 * streak(y, x) + 0.1 * clump(y, x));
        hair_img(y, x) = base * static_cast<float>(f) + cv::Vec3f(6, 6, 6);
      }
    }
    for (int y = 0; y < size.height; ++y) {
      for (int x = 0; x < size.width; ++x) {
        const float a = hair(y, x);
        if (a > 0) img(y, x) = img(y, x) * (1.0f - a) + hair_img(y, x) * a;
      }
    }
    static const cv::Vec3b kShirts[] = {{120, 60, 30}, {60, 60, 60}, {40, 110, 40},
                                            {140, 140, 140}, {50, 40, 120}, {110, 40, 90}};
    const cv::Vec3f shirt_colour = F(kShirts[rng.uniform(0, 6)]);
    const cv::Mat1f fabric = Noise(size, 2.5 * px, rng);
    for (int y = 0; y < size.height; ++y) {
      for (int x = 0; x < size.width; ++x) {
        const float a = shirt_mask(y, x);
        if (a > 0) {
          img(y, x) = img(y, x) * (1.0f - a) +
                      shirt_colour * static_cast<float>(1.0 + 0.06 * fabric(y, x)) * a;
        }
      }
    }
  }

  PersonImages out;
  {
    cv::Mat1f a1 = cv::max(face_mask, ears), a2 = cv::max(neck_mask, hair);
    cv::Mat1f alpha = cv::max(a1, a2);
    alpha = cv::max(alpha, shirt_mask);
    cv::Mat3b bgr;
    img.convertTo(bgr, CV_8UC3);
    cv::Mat1b a8;
    alpha.convertTo(a8, CV_8U, 255.0);
    std::vector<cv::Mat> ch;
    cv::split(bgr, ch);
    ch.push_back(a8);
    cv::merge(ch, out.head_bgra);
    cv::Mat1b h8;
    hair.convertTo(h8, CV_8U, 255.0);
    const cv::Mat1b white(size, uchar{255});
    cv::merge(std::vector<cv::Mat>{white, white, white, h8}, out.hair_bgra);
  }

  // --- Eyeballs: sclera, iris with radial streaks, pupil, a highlight -------------------------
  {
    cv::Mat3f eye(size, cv::Vec3f(200, 208, 222));
    const cv::Mat1f vein_noise = Noise(size, 2 * px, rng);
    const cv::Vec3f iris = F(look.iris);
    const double phase1 = rng.uniform(0.0, 6.28), phase2 = rng.uniform(0.0, 6.28);
    const cv::Mat1f iris_noise = Noise(size, 1.3 * px, rng);
    for (Part part : {Part::kEyeLeft, Part::kEyeRight}) {
      const EyeGeom g = EyeGeometry(s, tf, part);
      const double r_iris = 0.215 * g.width;
      const double half = 0.5 * g.width;
      const cv::Rect roi = cv::Rect(cvFloor(g.centre.x - 1.5 * half), cvFloor(g.centre.y - half),
                                    cvCeil(3 * half), cvCeil(2 * half)) &
                           cv::Rect(0, 0, size.width, size.height);
      for (int y = roi.y; y < roi.y + roi.height; ++y) {
        for (int x = roi.x; x < roi.x + roi.width; ++x) {
          const double dx = x - g.centre.x, dy = y - g.centre.y;
          const double rho = std::hypot(dx, dy) / r_iris;
          cv::Vec3f c;
          if (rho < 1.0) {
            const double th = std::atan2(dy, dx);
            const double streaks = 0.5 * std::sin(37 * th + phase1) + 0.3 * std::sin(23 * th + phase2);
            double f = 0.75 + 0.18 * streaks + 0.12 * iris_noise(y, x);
            if (rho > 0.82) f *= 0.45;                        // limbal ring
            if (rho < 0.55) f *= 1.15;                        // collarette
            c = iris * static_cast<float>(f);
            if (rho < 0.36) c = cv::Vec3f(18, 16, 16);        // pupil
          } else {
            // Sclera, darker towards the corners (the eyeball curves away), faint veins.
            const double side = std::min(1.0, std::abs(dx) / (1.2 * half));
            const double f = 1.0 - 0.22 * side * side;
            c = cv::Vec3f(200, 208, 222) * static_cast<float>(f);
            c[2] += static_cast<float>(12 * side + 4 * vein_noise(y, x));
          }
          eye(y, x) = c;
        }
      }
      const cv::Point2d hl = g.centre + cv::Point2d(-0.35 * r_iris, -0.38 * r_iris);
      Blend(eye, EllipseMask(size, hl, {0.14 * r_iris, 0.14 * r_iris}, 0, 0.4 * px),
            cv::Vec3f(250, 250, 250), 0.9);
    }
    eye.convertTo(out.eyeballs, CV_8UC3);
  }

  // --- Mouth cavity: dark, with the upper teeth just under the neutral mouth line -------------
  {
    cv::Mat3f cav(size, cv::Vec3f(28, 22, 55));
    const cv::Point2d cl = P(landmarks::kMouthCornerLeft), cr = P(landmarks::kMouthCornerRight);
    const cv::Point2d mc = 0.5 * (cl + cr);
    const double hw = 0.5 * (cr.x - cl.x);
    Blend(cav, EllipseMask(size, mc + cv::Point2d(0, 0.2 * u), {0.7 * hw, 0.12 * u}, 0, 0.04 * u),
          cv::Vec3f(80, 70, 160), 0.8);  // tongue
    const InnerLipLayout layout = MakeInnerLipLayout(s);
    const std::vector<Eigen::Vector2d> inner = InnerLipPoints(layout, s, s);
    const double line_y = tf.FromFace(inner[layout.upper.size() / 2]).y;
    const cv::Rect2d teeth(mc.x - 0.78 * hw, line_y - 0.03 * u, 1.56 * hw, 0.1 * u);
    cv::Mat1b tooth(size, uchar{0});
    cv::rectangle(tooth, cv::Point(cvRound(teeth.x), cvRound(teeth.y)),
                  cv::Point(cvRound(teeth.x + teeth.width), cvRound(teeth.y + teeth.height)),
                  cv::Scalar(255), cv::FILLED);
    cv::Mat1f tooth_mask = ToFloat(tooth, 0.8 * px);
    Blend(cav, tooth_mask, cv::Vec3f(205, 220, 232), 1.0);
    for (double x = -0.75; x <= 0.76; x += 0.25) {
      const double tx = mc.x + x * hw;
      Shade(cav, LineMask(size, {{tx, teeth.y}, {tx, teeth.y + teeth.height}}, 1.2 * px, false,
                          0.5 * px), 0.6);
    }
    for (int y = 0; y < size.height; ++y) {
      for (int x = 0; x < size.width; ++x) {
        const double d = std::abs(x - mc.x) / std::max(1.0, hw);
        cav(y, x) *= static_cast<float>(std::clamp(1.0 - 0.5 * d * d, 0.4, 1.0));
      }
    }
    cav.convertTo(out.cavity, CV_8UC3);
  }
  return out;
}

cv::Mat RenderBackground(const Person& person, cv::Size size, uint64_t seed) {
  cv::RNG rng(MixSeed(seed, 0xBAC0000ULL + static_cast<uint64_t>(person.id)));
  const double scale = std::max(size.width, size.height) / 640.0;
  const cv::Mat1f mix = Noise(size, 160 * scale, rng), mid = Noise(size, 14 * scale, rng);
  const cv::Mat1f fine = Noise(size, 2.5 * scale, rng), weave = Noise(size, 5 * scale, rng, 6.0);
  const cv::Vec3f a = F(person.look.background_a), b = F(person.look.background_b);
  cv::Mat3f bg(size);
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      const double t = 1.0 / (1.0 + std::exp(-2.0 * mix(y, x)));
      const double vx = (x - 0.5 * size.width) / size.width, vy = (y - 0.45 * size.height) / size.height;
      const double light = (1.0 - 0.5 * (vx * vx + vy * vy)) * (1.0 - 0.15 * y / size.height);
      const double f = light * (1.0 + 0.06 * mid(y, x) + 0.04 * fine(y, x) + 0.03 * weave(y, x));
      bg(y, x) = (a * static_cast<float>(1 - t) + b * static_cast<float>(t)) * static_cast<float>(f);
    }
  }
  // A few soft shapes (furniture, a picture frame) at random places.
  for (int k = 0; k < 5; ++k) {
    const cv::Point2d c(rng.uniform(0.0, 1.0 * size.width), rng.uniform(0.0, 1.0 * size.height));
    const cv::Size2d axes(rng.uniform(30.0, 140.0) * scale, rng.uniform(30.0, 140.0) * scale);
    cv::Mat1b m(size, uchar{0});
    if (k % 2 == 0) {
      cv::rectangle(m, cv::Rect(cvRound(c.x), cvRound(c.y), cvRound(axes.width), cvRound(axes.height)),
                    cv::Scalar(255), cv::FILLED);
    } else {
      cv::ellipse(m, c, axes, 0, 0, 360, cv::Scalar(255), cv::FILLED, cv::LINE_AA);
    }
    Shade(bg, ToFloat(m, 2.0 * scale), rng.uniform(0.8, 1.2));
  }
  cv::Mat out;
  bg.convertTo(out, CV_8UC3);
  return out;
}

}  // namespace expcap::samples::internal
