// Per-frame rendering: piecewise-affine warp of the person's neutral texture onto the frame's
// shape and head pose, then eyeballs and mouth cavity inside the current outlines, lighting
// drift and sensor noise. The warp maps every mesh vertex exactly, so the material under each
// truth point is the same in every frame (up to bilinear resampling).
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <utility>
#include <vector>

#include <Eigen/LU>

#include <opencv2/imgproc.hpp>

#include "expcap/base/error.h"
#include "expcap/samples/synthetic.h"
#include "geometry.h"
#include "render.h"

namespace expcap::samples {

using landmarks::Affine2d;
using landmarks::kNumPoints;
using landmarks::Part;
using landmarks::Shape;

struct ClipGenerator::Model {
  Person person;
  ClipOptions options;
  internal::TextureFrame tex;
  internal::PersonImages images;
  cv::Mat background;
  internal::InnerLipLayout lips;
  std::vector<Eigen::Vector2d> rigid_in_face;   // forehead, ring and border vertices
  // Satellite vertices: a small ring around each brow, nose and jaw point that moves with it,
  // so the skin right around the point translates with it instead of being sheared (block
  // matching then sees pure translation there). Owner point and neutral offset, face frame.
  std::vector<std::pair<int, Eigen::Vector2d>> satellites;
  std::vector<Eigen::Vector2d> vertices_in_tex; // all mesh vertices, neutral, texture pixels
  std::vector<std::array<int, 3>> triangles;
  std::array<double, 4> head_phase{};
  std::array<double, 3> light_phase{};
  std::array<double, 3> extra_phase{};  // yaw, blink, talk (drawn after the others)

  // Mesh vertices for a shape in the face frame: 59 points, inner lips, rigid points.
  std::vector<Eigen::Vector2d> Vertices(const Shape& shape_in_face) const {
    std::vector<Eigen::Vector2d> v(shape_in_face.points.begin(), shape_in_face.points.end());
    const auto inner = internal::InnerLipPoints(lips, person.neutral_in_face, shape_in_face);
    v.insert(v.end(), inner.begin(), inner.end());
    v.insert(v.end(), rigid_in_face.begin(), rigid_in_face.end());
    for (const auto& [owner, offset] : satellites) v.push_back(shape_in_face[owner] + offset);
    return v;
  }
  Affine2d FaceFromTexture() const {
    Affine2d a;
    a << 1.0 / tex.scale, 0, -tex.offset.x / tex.scale, 0, 1.0 / tex.scale, -tex.offset.y / tex.scale;
    return a;
  }
};

namespace {

Eigen::Vector2d Transform(const Affine2d& a, const Eigen::Vector2d& p) {
  return a.leftCols<2>() * p + a.col(2);
}

// Triangulation of the mesh: Delaunay over the vertices in the neutral texture, with the lips
// held slightly apart so the mouth gap gets triangles of its own (they have zero area while the
// mouth is closed and are covered by the cavity once it opens).
std::vector<std::array<int, 3>> Triangulate(const std::vector<Eigen::Vector2d>& pts,
                                            cv::Size size) {
  cv::Subdiv2D subdiv(cv::Rect(-4, -4, size.width + 8, size.height + 8));
  for (const auto& p : pts) subdiv.insert(cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y())));
  std::vector<cv::Vec6f> list;
  subdiv.getTriangleList(list);
  auto find = [&](float x, float y) {
    for (size_t i = 0; i < pts.size(); ++i) {
      if (std::abs(pts[i].x() - x) < 0.05 && std::abs(pts[i].y() - y) < 0.05) return static_cast<int>(i);
    }
    return -1;
  };
  std::vector<std::array<int, 3>> tris;
  for (const auto& t : list) {
    const int a = find(t[0], t[1]), b = find(t[2], t[3]), c = find(t[4], t[5]);
    if (a < 0 || b < 0 || c < 0) continue;
    tris.push_back({a, b, c});
  }
  return tris;
}

// Renders the texture through the mesh into `frame` (alpha over what is there). Vertices in
// texture pixels (src) and image pixels (dst); pixel centres at integer coordinates.
void WarpMesh(const cv::Mat& texture_bgra, const std::vector<Eigen::Vector2d>& src,
              const std::vector<Eigen::Vector2d>& dst,
              const std::vector<std::array<int, 3>>& tris, cv::Mat& frame) {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const auto& p : dst) {
    x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
  }
  const cv::Rect roi = cv::Rect(cvFloor(x0), cvFloor(y0), cvCeil(x1) - cvFloor(x0) + 1,
                                cvCeil(y1) - cvFloor(y0) + 1) &
                       cv::Rect(0, 0, frame.cols, frame.rows);
  if (roi.empty()) return;
  cv::Mat1f map_x(roi.size(), -1e4f), map_y(roi.size(), -1e4f);
  for (const auto& t : tris) {
    const Eigen::Vector2d d0 = dst[static_cast<size_t>(t[0])], d1 = dst[static_cast<size_t>(t[1])],
                          d2 = dst[static_cast<size_t>(t[2])];
    const Eigen::Vector2d s0 = src[static_cast<size_t>(t[0])], s1 = src[static_cast<size_t>(t[1])],
                          s2 = src[static_cast<size_t>(t[2])];
    Eigen::Matrix2d D;
    D << d1 - d0, d2 - d0;
    const double det = D.determinant();
    if (std::abs(det) < 1e-9) continue;
    const Eigen::Matrix2d Dinv = D.inverse();
    Eigen::Matrix2d S;
    S << s1 - s0, s2 - s0;
    const Eigen::Matrix2d M = S * Dinv;  // texture from image, linear part
    const int bx0 = std::max(roi.x, cvFloor(std::min({d0.x(), d1.x(), d2.x()})));
    const int bx1 = std::min(roi.x + roi.width - 1, cvCeil(std::max({d0.x(), d1.x(), d2.x()})));
    const int by0 = std::max(roi.y, cvFloor(std::min({d0.y(), d1.y(), d2.y()})));
    const int by1 = std::min(roi.y + roi.height - 1, cvCeil(std::max({d0.y(), d1.y(), d2.y()})));
    // Scanline rasterisation: along a row, the barycentric coordinates (b, g) of pixel x are
    // linear in x, so each row's span inside the triangle is an interval found analytically.
    constexpr double kEps = 1e-7;
    const double b_dx = Dinv(0, 0), g_dx = Dinv(1, 0);
    for (int y = by0; y <= by1; ++y) {
      const double qy = y - d0.y();
      const double b0 = Dinv(0, 1) * qy - Dinv(0, 0) * d0.x();  // b at x = 0
      const double g0 = Dinv(1, 1) * qy - Dinv(1, 0) * d0.x();
      double lo = bx0, hi = bx1;
      // Each constraint c0 + c1 * x >= -eps narrows [lo, hi].
      auto clip = [&](double c0, double c1) {
        if (std::abs(c1) < 1e-15) {
          if (c0 < -kEps) hi = lo - 1;
          return;
        }
        const double x = (-kEps - c0) / c1;
        if (c1 > 0) lo = std::max(lo, x); else hi = std::min(hi, x);
      };
      clip(b0, b_dx);
      clip(g0, g_dx);
      clip(1.0 - b0 - g0, -b_dx - g_dx);
      const int xs = std::max(bx0, static_cast<int>(std::ceil(lo)));
      const int xe = std::min(bx1, static_cast<int>(std::floor(hi)));
      if (xs > xe) continue;
      float* mx = map_x.ptr<float>(y - roi.y);
      float* my = map_y.ptr<float>(y - roi.y);
      Eigen::Vector2d src_x = s0 + M * Eigen::Vector2d(xs - d0.x(), qy);
      const Eigen::Vector2d step = M.col(0);
      for (int x = xs; x <= xe; ++x, src_x += step) {
        mx[x - roi.x] = static_cast<float>(src_x.x());
        my[x - roi.x] = static_cast<float>(src_x.y());
      }
    }
  }
  cv::Mat layer;
  cv::remap(texture_bgra, layer, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(0, 0, 0, 0));
  cv::Mat out = frame(roi);
  for (int y = 0; y < roi.height; ++y) {
    const cv::Vec4b* l = layer.ptr<cv::Vec4b>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < roi.width; ++x) {
      const int a = l[x][3];
      if (a == 0) continue;
      for (int c = 0; c < 3; ++c) o[x][c] = static_cast<uchar>((l[x][c] * a + o[x][c] * (255 - a) + 127) / 255);
    }
  }
}

constexpr int kShift = 4;
std::vector<cv::Point> Fixed(const std::vector<cv::Point2d>& pts, cv::Point2d origin) {
  std::vector<cv::Point> out;
  for (const auto& p : pts) {
    out.emplace_back(cvRound((p.x - origin.x) * 16), cvRound((p.y - origin.y) * 16));
  }
  return out;
}

// The image pixels of `roi` of a layer (CV_8UC3).
using LayerFn = std::function<cv::Mat(const cv::Rect& roi)>;

// `layer_tex` (texture frame) moved rigidly by image_from_tex; it must outlive the function.
LayerFn RigidLayer(const cv::Mat& layer_tex, const Affine2d& image_from_tex) {
  return [&layer_tex, image_from_tex](const cv::Rect& roi) {
    // Texture position of roi pixel (x, y) = tex_from_image (x + rx, y + ry).
    const Affine2d tex_from_image = landmarks::Inverse(image_from_tex);
    cv::Mat m(2, 3, CV_64F);
    for (int r = 0; r < 2; ++r) {
      m.at<double>(r, 0) = tex_from_image(r, 0);
      m.at<double>(r, 1) = tex_from_image(r, 1);
      m.at<double>(r, 2) = tex_from_image(r, 2) + tex_from_image(r, 0) * roi.x + tex_from_image(r, 1) * roi.y;
    }
    cv::Mat layer;
    cv::warpAffine(layer_tex, layer, m, roi.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                   cv::BORDER_REPLICATE);
    return layer;
  };
}

// Shows the layer inside the closed outline (image pixels), optionally darkened by `shadow_line`
// (image pixels) of width shadow_px.
void CompositeInside(const LayerFn& layer_of, const std::vector<cv::Point2d>& smooth,
                     const std::vector<cv::Point2d>& poly,
                     const std::vector<cv::Point2d>& shadow_line, double shadow_px, cv::Mat& frame) {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const auto& p : smooth) {
    x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
  }
  const int pad = 3 + cvCeil(shadow_px);
  const cv::Rect roi = cv::Rect(cvFloor(x0) - pad, cvFloor(y0) - pad, cvCeil(x1 - x0) + 2 * pad + 1,
                                cvCeil(y1 - y0) + 2 * pad + 1) &
                       cv::Rect(0, 0, frame.cols, frame.rows);
  if (roi.empty()) return;
  const cv::Point2d origin(roi.x, roi.y);
  cv::Mat1b mask(roi.size(), uchar{0});
  cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{Fixed(smooth, origin)}, cv::Scalar(255),
               cv::LINE_AA, kShift);
  cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{Fixed(poly, origin)}, cv::Scalar(255),
               cv::LINE_8, kShift);
  cv::Mat1b shadow(roi.size(), uchar{0});
  if (!shadow_line.empty()) {
    cv::polylines(shadow, std::vector<std::vector<cv::Point>>{Fixed(shadow_line, origin)}, false,
                  cv::Scalar(255), std::max(1, cvRound(shadow_px)), cv::LINE_AA, kShift);
    cv::GaussianBlur(shadow, shadow, cv::Size(), std::max(0.5, 0.5 * shadow_px));
  }
  const cv::Mat layer = layer_of(roi);
  cv::Mat out = frame(roi);
  for (int y = 0; y < roi.height; ++y) {
    const cv::Vec3b* l = layer.ptr<cv::Vec3b>(y);
    const uchar* mk = mask.ptr<uchar>(y);
    const uchar* sh = shadow.ptr<uchar>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < roi.width; ++x) {
      if (mk[x] == 0) continue;
      const double a = mk[x] / 255.0, dark = 1.0 - 0.45 * sh[x] / 255.0;
      for (int c = 0; c < 3; ++c) {
        o[x][c] = cv::saturate_cast<uchar>(l[x][c] * dark * a + o[x][c] * (1.0 - a));
      }
    }
  }
}

std::vector<cv::Point2d> ToCvAll(const std::vector<Eigen::Vector2d>& pts) {
  std::vector<cv::Point2d> out;
  for (const auto& p : pts) out.push_back(internal::ToCv(p));
  return out;
}

void DrawLine(cv::Mat& frame, const std::vector<cv::Point2d>& pts, cv::Scalar colour,
              double thickness) {
  cv::polylines(frame, std::vector<std::vector<cv::Point>>{Fixed(pts, {0, 0})}, false, colour,
                std::max(1, cvRound(thickness)), cv::LINE_AA, kShift);
}

}  // namespace

ClipGenerator::ClipGenerator(const Person& person, const ClipOptions& options) {
  options.Check();
  Require(person.neutral_in_face.AllFinite(),
          "synthetic clip: person " + std::to_string(person.id) + " has non-finite neutral points");
  Require(person.face_scale_px > 0 && std::isfinite(person.face_scale_px),
          "synthetic clip: person " + std::to_string(person.id) + " has invalid face_scale_px");
  auto model = std::make_shared<Model>();
  model->person = person;
  model->options = options;
  internal::TextureFrame& tf = model->tex;
  tf.scale = options.iod_px / person.face_scale_px;
  tf.unit = options.iod_px;
  tf.size = cv::Size(cvRound(4.4 * tf.unit), cvRound(5.2 * tf.unit));
  tf.offset = cv::Point2d(2.2 * tf.unit, 2.0 * tf.unit);
  model->images = internal::RenderPersonImages(person, tf);
  if (!person.photo_bgr.empty()) {
    // MakePhotoPerson: the photo, resampled into the texture frame, is the head (opaque: the
    // mesh's border vertices bound it) and, shown inside the lids, the eyeballs; the drawn
    // mouth interior stays. No drawn hair, so no hair truth.
    const Affine2d photo_from_tex =
        landmarks::Compose(person.photo_from_face, model->FaceFromTexture());
    cv::Mat map(2, 3, CV_64F);
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 3; ++c) map.at<double>(r, c) = photo_from_tex(r, c);
    }
    cv::Mat bgr;
    cv::warpAffine(person.photo_bgr, bgr, map, tf.size, cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                   cv::BORDER_REPLICATE);
    cv::cvtColor(bgr, model->images.head_bgra, cv::COLOR_BGR2BGRA);
    model->images.eyeballs = bgr;
    model->images.hair_bgra = cv::Mat::zeros(tf.size, CV_8UC4);
  }
  model->background = internal::RenderBackground(person, cv::Size(options.width, options.height),
                                                 options.seed);
  model->lips = internal::MakeInnerLipLayout(person.neutral_in_face);

  // Rigid vertices (face frame pixels): a forehead row, temples, a ring around the head and the
  // texture's border. They move with the head only.
  const double u = person.face_scale_px;
  auto& rigid = model->rigid_in_face;
  for (double x : {-0.55, -0.28, 0.0, 0.28, 0.55}) rigid.emplace_back(x * u, -0.68 * u);
  rigid.emplace_back(-0.98 * u, -0.32 * u);
  rigid.emplace_back(0.98 * u, -0.32 * u);
  for (int k = 0; k < 20; ++k) {
    const double a = 2.0 * std::numbers::pi * k / 20.0;
    rigid.emplace_back(1.4 * u * std::cos(a), 0.15 * u + 2.0 * u * std::sin(a));
  }
  const double bx = 2.2 * u, top = -2.0 * u, bottom = 3.2 * u;
  for (double x : {-1.0, -0.5, 0.0, 0.5, 1.0}) {
    rigid.emplace_back(x * bx, top);
    rigid.emplace_back(x * bx, bottom);
  }
  for (double f : {0.2, 0.45, 0.7}) {
    rigid.emplace_back(-bx, top + f * (bottom - top));
    rigid.emplace_back(bx, top + f * (bottom - top));
  }
  {
    // Ring radius: 0.35 of the distance to the nearest other vertex (so neighbouring rings keep
    // 30 % of their spacing free to absorb the relative motion), at most 0.06 IOD.
    const std::vector<Eigen::Vector2d> base = model->Vertices(person.neutral_in_face);
    for (int i = 0; i < kNumPoints; ++i) {
      const Part part = landmarks::Point(i).part;
      if (part == Part::kEyeLeft || part == Part::kEyeRight || part == Part::kMouth) continue;
      double nearest = 1e18;
      for (size_t j = 0; j < base.size(); ++j) {
        if (static_cast<int>(j) != i) nearest = std::min(nearest, (base[j] - base[static_cast<size_t>(i)]).norm());
      }
      const double r = std::min(0.06 * u, 0.35 * nearest);
      if (r < 1.0) continue;
      for (int k = 0; k < 6; ++k) {
        const double a = std::numbers::pi * (2.0 * k + 1.0) / 6.0;
        model->satellites.emplace_back(i, Eigen::Vector2d(r * std::cos(a), r * std::sin(a)));
      }
    }
  }
  const std::vector<Eigen::Vector2d> neutral = model->Vertices(person.neutral_in_face);
  const Affine2d face_to_tex = landmarks::Inverse(model->FaceFromTexture());
  for (const auto& p : neutral) model->vertices_in_tex.push_back(Transform(face_to_tex, p));
  std::vector<Eigen::Vector2d> topology = model->vertices_in_tex;
  const size_t n_inner = model->lips.upper.size();
  for (size_t j = 0; j < n_inner; ++j) {
    topology[kNumPoints + j].y() -= 0.02 * tf.unit;
    topology[kNumPoints + n_inner + j].y() += 0.02 * tf.unit;
  }
  model->triangles = Triangulate(topology, tf.size);
  Require(model->triangles.size() > 60, "synthetic clip: face mesh triangulation failed");

  cv::RNG rng(internal::MixSeed(options.seed, 0x4EAD0000ULL + static_cast<uint64_t>(person.id)));
  for (double& p : model->head_phase) p = rng.uniform(0.0, 2.0 * std::numbers::pi);
  for (double& p : model->light_phase) p = rng.uniform(0.0, 2.0 * std::numbers::pi);
  for (double& p : model->extra_phase) p = rng.uniform(0.0, 2.0 * std::numbers::pi);
  model_ = std::move(model);
}

ClipGenerator::~ClipGenerator() = default;
ClipGenerator::ClipGenerator(const ClipGenerator&) = default;
ClipGenerator& ClipGenerator::operator=(const ClipGenerator&) = default;
ClipGenerator::ClipGenerator(ClipGenerator&&) noexcept = default;
ClipGenerator& ClipGenerator::operator=(ClipGenerator&&) noexcept = default;

int ClipGenerator::num_frames() const { return model_->options.frames; }
const Person& ClipGenerator::person() const { return model_->person; }
const ClipOptions& ClipGenerator::options() const { return model_->options; }
double ClipGenerator::TimestampOf(int k) const { return k / model_->options.fps; }

namespace {

// Depth of each point in front of the eye corners' plane, in IOD units, for the yaw of
// ClipOptions::yaw_deg: a mean-face relief (nose tip ~0.55 IOD forward, the jaw contour receding
// to ~0.7 IOD behind at ear level), enough to make an out-of-plane turn move the parts unequally.
constexpr double kLidDepthIod = 0.03;
double DepthIod(int i) {
  if (i <= 16) {
    const double u = (i - 8) / 8.0;  // -1 (ear level) .. 0 (chin) .. 1
    return 0.1 - 0.8 * u * u;
  }
  if (i <= 26) return 0.05;                 // brows
  if (i == 27) return 0.1;                  // nose bridge top
  if (i == 28) return 0.35;                 // lower bridge
  if (i == 29) return 0.55;                 // tip
  if (i <= 34) return i == 32 ? 0.45 : (i == 30 || i == 34 ? 0.3 : 0.4);  // nose base
  if (i == 35 || i == 44) return -0.15;     // outer eye corners
  if (i <= 46) return i == 38 || i == 41 ? 0.0 : kLidDepthIod;  // inner corners, lids
  if (i == 47 || i == 53) return 0.15;      // mouth corners
  return i == 50 || i == 56 ? 0.35 : 0.28;  // lips
}

// The head's out-of-plane turn at time t (seconds), radians.
double YawAt(const ClipGenerator::Model& m, double t) {
  const ClipOptions& o = m.options;
  return o.yaw_deg * std::numbers::pi / 180.0 *
         std::sin(2 * std::numbers::pi * t / (0.9 * o.head.period_s) + m.extra_phase[0]);
}

// YawAt frame k (0 without turns).
double YawOf(const ClipGenerator::Model& m, int k) {
  return m.options.yaw_deg > 0 ? YawAt(m, k / m.options.fps) : 0.0;
}

// The outer and inner corner of the eye `part` (expcap59 indices).
std::pair<int, int> EyeCorners(Part part) {
  return part == Part::kEyeLeft
             ? std::pair{landmarks::kOuterEyeCornerLeft, landmarks::kInnerEyeCornerLeft}
             : std::pair{landmarks::kOuterEyeCornerRight, landmarks::kInnerEyeCornerRight};
}

// Depth (IOD units, as DepthIod) of the visible eyeball surface of `part` at face-frame x
// (neutral face): the lids' depth over the middle of the eye, falling to each corner's depth at
// the corner as (|u|^4, u = -1 .. 1 between the corners) and that depth beyond it: flat where the
// iris shows, curved back where the eyeball meets the canthus.
double EyeballDepthIod(const ClipGenerator::Model& m, Part part, double x_face) {
  const Shape& n = m.person.neutral_in_face;
  const auto [outer, inner] = EyeCorners(part);
  const double xo = n[outer].x(), xi = n[inner].x();
  const double u = std::clamp((x_face - 0.5 * (xo + xi)) / (0.5 * (xi - xo)), -1.0, 1.0);
  const double corner = u < 0 ? DepthIod(outer) : DepthIod(inner);
  const double u2 = u * u;
  return kLidDepthIod + (corner - kLidDepthIod) * u2 * u2;
}

// The eyeball layer of `part` turned by `yaw` (radians) as Turn turns points, each column at its
// EyeballDepthIod: neutral face-frame x -> turned x = x cos + depth(x) iod sin. Near a corner the
// surface is steep enough to fold under a large turn (the far side of the eyeball turns away), so
// the map is inverted by a 1D depth buffer over the eye's columns: the front-most (largest depth)
// neutral column wins. Beyond the corners the depth is the corner's and the map linear.
LayerFn TurnedEyeballLayer(const ClipGenerator::Model& m, Part part, const Affine2d& image_from_face,
                           double yaw) {
  const Affine2d face_from_image = landmarks::Inverse(image_from_face);
  const Affine2d tex_from_face = landmarks::Inverse(m.FaceFromTexture());
  const Shape& n = m.person.neutral_in_face;
  const double iod = n.InterOcularDistance();
  const double c = std::cos(yaw), s = std::sin(yaw);
  const auto [outer, inner] = EyeCorners(part);
  const double lo = std::min(n[outer].x(), n[inner].x()), hi = std::max(n[outer].x(), n[inner].x());
  // Depth buffer over the turned columns around the corners' turned positions, a 500th of the
  // eye's width a cell (face-frame units).
  const double h = std::max(hi - lo, 1e-6) / 500.0;
  const auto turned = [&](double x) { return x * c + EyeballDepthIod(m, part, x) * iod * s; };
  const double t_lo = turned(lo), t_hi = turned(hi);
  const double t0 = std::min(t_lo, t_hi) - 1.0, t1 = std::max(t_lo, t_hi) + 1.0;
  const int cells = static_cast<int>(std::ceil((t1 - t0) / h)) + 1;
  std::vector<double> neutral_at(static_cast<size_t>(cells), std::numeric_limits<double>::quiet_NaN());
  std::vector<double> depth_at(static_cast<size_t>(cells), -std::numeric_limits<double>::infinity());
  const int steps = static_cast<int>(std::ceil((hi - lo) / h));
  for (int j = 0; j < steps; ++j) {
    const double xa = lo + (hi - lo) * j / steps, xb = lo + (hi - lo) * (j + 1) / steps;
    const double ta = turned(xa), tb = turned(xb);
    const double za = EyeballDepthIod(m, part, xa), zb = EyeballDepthIod(m, part, xb);
    const int k0 = static_cast<int>(std::ceil((std::min(ta, tb) - t0) / h));
    const int k1 = static_cast<int>(std::floor((std::max(ta, tb) - t0) / h));
    for (int k = std::max(k0, 0); k <= std::min(k1, cells - 1); ++k) {
      const double w = tb == ta ? 0.0 : (t0 + k * h - ta) / (tb - ta);
      const double z = za + w * (zb - za);
      if (z > depth_at[static_cast<size_t>(k)]) {
        depth_at[static_cast<size_t>(k)] = z;
        neutral_at[static_cast<size_t>(k)] = xa + w * (xb - xa);
      }
    }
  }
  const double z_lo = EyeballDepthIod(m, part, lo), z_hi = EyeballDepthIod(m, part, hi);
  const auto neutral_of = [=](double t) {
    const double u = (t - t0) / h;
    const int k = static_cast<int>(std::floor(u));
    if (k >= 0 && k + 1 < cells) {
      const double a = neutral_at[static_cast<size_t>(k)], b = neutral_at[static_cast<size_t>(k + 1)];
      if (std::isfinite(a) && std::isfinite(b)) return a + (u - k) * (b - a);
      if (std::isfinite(a)) return a;
      if (std::isfinite(b)) return b;
    }
    // Outside the eye's columns: the depth of the nearer corner, a linear map.
    const bool low_side = std::abs(t - t_lo) < std::abs(t - t_hi);
    return (t - (low_side ? z_lo : z_hi) * iod * s) / c;
  };
  return [&m, face_from_image, tex_from_face, neutral_of](const cv::Rect& roi) {
    cv::Mat1f map_x(roi.size()), map_y(roi.size());
    for (int y = 0; y < roi.height; ++y) {
      for (int x = 0; x < roi.width; ++x) {
        const Eigen::Vector2d t = Transform(face_from_image, Eigen::Vector2d(x + roi.x, y + roi.y));
        const Eigen::Vector2d tex = Transform(tex_from_face, Eigen::Vector2d(neutral_of(t.x()), t.y()));
        map_x(y, x) = static_cast<float>(tex.x());
        map_y(y, x) = static_cast<float>(tex.y());
      }
    }
    cv::Mat layer;
    cv::remap(m.images.eyeballs, layer, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    return layer;
  };
}

// A face-frame shape turned out of plane by `yaw` (radians) about the vertical axis through the
// face-frame origin, seen orthographically: x' = x cos(yaw) + depth sin(yaw) (DepthIod, times
// the person's IOD in face-frame pixels).
void Turn(Shape& s, double yaw, double iod) {
  for (int i = 0; i < kNumPoints; ++i) {
    s[i].x() = s[i].x() * std::cos(yaw) + DepthIod(i) * iod * std::sin(yaw);
  }
}

double Smooth01(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

}  // namespace

Shape ClipGenerator::TruthInFace(int k) const {
  const Model& m = *model_;
  const ClipOptions& o = m.options;
  const double t = TimestampOf(k);
  const double a = IntensityAt(m.person, o, t);
  Shape s = m.person.neutral_in_face + PersonExpressionDisplacement(m.person, o.expression, a);
  const double iod = m.person.neutral_in_face.InterOcularDistance();
  if (o.talk > 0) {
    // Syllables at ~4 Hz whose depth varies slowly; the lower lip and the chin go down.
    const double open = o.talk * iod * std::max(0.0, std::sin(2 * std::numbers::pi * 4.0 * t + m.extra_phase[2])) *
                        (0.6 + 0.4 * std::sin(2 * std::numbers::pi * 0.7 * t + m.extra_phase[0]));
    for (int i = 54; i <= 58; ++i) s[i].y() += open * (i == 54 || i == 58 ? 0.7 : 1.0);
    s[landmarks::kMouthCornerLeft].y() += 0.3 * open;
    s[landmarks::kMouthCornerRight].y() += 0.3 * open;
    for (int i = 4; i <= 12; ++i) s[i].y() += 0.8 * open * (1.0 - std::abs(i - 8) / 5.0);
  }
  if (o.blink_every_s > 0) {
    // Phase within the blink period: closing over 0.1 s, opening over 0.15 s.
    const double period = o.blink_every_s;
    const double tau = std::fmod(t + period * m.extra_phase[1] / (2 * std::numbers::pi), period);
    const double c = tau < 0.1 ? Smooth01(tau / 0.1) : 1.0 - Smooth01((tau - 0.1) / 0.15);
    // Upper lid point -> the lower lid point below it (expcap indices, point-scheme.md).
    constexpr std::array<std::array<int, 2>, 4> kLids = {{{36, 40}, {37, 39}, {42, 46}, {43, 45}}};
    for (const auto& [up, low] : kLids) {
      const double gap = s[low].y() - s[up].y();
      s[up].y() += 0.85 * c * gap;
      s[low].y() -= 0.1 * c * gap;
    }
  }
  if (o.yaw_deg > 0) Turn(s, YawOf(m, k), iod);
  return s;
}

namespace {

// ImageFromFace at time t (seconds): smooth sinusoids with the clip's phases.
Affine2d HeadPoseAt(const ClipGenerator::Model& m, double t) {
  const HeadMotion& h = m.options.head;
  const double w = 2.0 * std::numbers::pi / h.period_s;
  const double tx = h.translation_px * std::sin(w * t + m.head_phase[0]);
  const double ty = 0.6 * h.translation_px * std::sin(w * t / 1.3 + m.head_phase[1]);
  // Rotation in degrees; positive turns clockwise on screen (image y points down).
  const double rot = h.rotation_deg * std::numbers::pi / 180.0 * std::sin(w * t / 1.1 + m.head_phase[2]);
  const double scale = m.tex.scale * (1.0 + h.scale * std::sin(w * t / 1.7 + m.head_phase[3]));
  const double c = std::cos(rot) * scale, s = std::sin(rot) * scale;
  Affine2d a;
  a << c, -s, 0.5 * m.options.width + tx, s, c, 0.4 * m.options.height + ty;
  return a;
}

}  // namespace

Affine2d ClipGenerator::ImageFromFace(int k) const { return HeadPoseAt(*model_, TimestampOf(k)); }

cv::Mat ClipGenerator::RenderHairMask(int k) const {
  const Model& m = *model_;
  Require(k >= 0 && k < m.options.frames, "synthetic clip: frame " + std::to_string(k) +
                                              " out of range [0, " +
                                              std::to_string(m.options.frames) + ")");
  const Affine2d image_from_face = ImageFromFace(k);
  const std::vector<Eigen::Vector2d> verts_face = m.Vertices(TruthInFace(k));
  std::vector<Eigen::Vector2d> verts_img;
  verts_img.reserve(verts_face.size());
  for (const auto& p : verts_face) verts_img.push_back(Transform(image_from_face, p));
  cv::Mat frame(m.options.height, m.options.width, CV_8UC3, cv::Scalar(0, 0, 0));
  WarpMesh(m.images.hair_bgra, m.vertices_in_tex, verts_img, m.triangles, frame);
  cv::Mat coverage;
  cv::extractChannel(frame, coverage, 0);
  return coverage;
}

Shape ClipGenerator::TruthInImage(int k) const {
  return landmarks::Apply(ImageFromFace(k), TruthInFace(k));
}

cv::Mat ClipGenerator::RenderFrame(int k, Shape* truth_in_image) const {
  const Model& m = *model_;
  Require(k >= 0 && k < m.options.frames, "synthetic clip: frame " + std::to_string(k) +
                                              " out of range [0, " +
                                              std::to_string(m.options.frames) + ")");
  const Shape face = TruthInFace(k);
  const Affine2d image_from_face = ImageFromFace(k);
  const Affine2d image_from_tex = landmarks::Compose(image_from_face, m.FaceFromTexture());
  const std::vector<Eigen::Vector2d> verts_face = m.Vertices(face);
  std::vector<Eigen::Vector2d> verts_img;
  verts_img.reserve(verts_face.size());
  for (const auto& p : verts_face) verts_img.push_back(Transform(image_from_face, p));

  cv::Mat frame = m.background.clone();
  WarpMesh(m.images.head_bgra, m.vertices_in_tex, verts_img, m.triangles, frame);
  const double iod_img = m.options.iod_px * std::sqrt(std::abs(image_from_face.leftCols<2>().determinant())) /
                         m.tex.scale;

  const bool photo = !m.person.photo_bgr.empty();
  // The eyeballs move with the head and turn with it, not with the lids (a blink covers them, a
  // surprise shows more of them). Turned, their visible surface has depths of its own
  // (EyeballDepthIod): the lids' at the middle, so an iris moves as the lids do, and each
  // corner's at its corner, so a photo's own corner (skin: canthus, caruncle, lid margins)
  // moves with the corner point, as a real eye's opening ends at its canthus. Without a turn:
  // the head's own motion, rigidly.
  const double yaw = YawOf(m, k);
  const auto eyeballs_of = [&](Part part) -> LayerFn {
    if (yaw == 0.0) return RigidLayer(m.images.eyeballs, image_from_tex);
    return TurnedEyeballLayer(m, part, image_from_face, yaw);
  };
  // Eyes: the eyeball layer inside the current lid outline, a shadow under the upper lid, the
  // lash line along it.
  for (Part part : {Part::kEyeLeft, Part::kEyeRight}) {
    std::vector<cv::Point2d> contour;
    std::vector<int> up, low;
    for (int i : landmarks::PartPoints(part)) {
      contour.push_back(internal::ToCv(verts_img[static_cast<size_t>(i)]));
      if (!internal::NameHas(i, "lower")) up.push_back(i);
      if (!internal::NameHas(i, "upper")) low.push_back(i);
    }
    auto by_face_x = [&](int a, int b) { return face[a].x() < face[b].x(); };
    std::sort(up.begin(), up.end(), by_face_x);
    std::sort(low.begin(), low.end(), by_face_x);
    std::vector<cv::Point2d> upper, lower;
    for (int i : up) upper.push_back(internal::ToCv(verts_img[static_cast<size_t>(i)]));
    for (int i : low) lower.push_back(internal::ToCv(verts_img[static_cast<size_t>(i)]));
    upper = internal::CatmullRom(upper, 8, false);
    lower = internal::CatmullRom(lower, 8, false);
    // A photo's own lids and lashes move with the mesh: no drawn shadow under the lid, no lines.
    CompositeInside(eyeballs_of(part), internal::CatmullRom(contour, 8, true),
                    contour, photo ? std::vector<cv::Point2d>{} : upper,
                    photo ? 0.0 : 0.035 * iod_img, frame);
    if (photo) continue;
    DrawLine(frame, lower, cv::Scalar(m.person.look.skin[0] * 0.6, m.person.look.skin[1] * 0.55,
                                      m.person.look.skin[2] * 0.6),
             std::max(1.0, 0.008 * iod_img));
    DrawLine(frame, upper, cv::Scalar(28, 24, 26), std::max(1.0, 0.022 * iod_img));
  }

  // Mouth: the cavity inside the inner lips when they part.
  {
    const size_t n = m.lips.upper.size();
    double gap = 0;
    for (size_t j = 0; j < n; ++j) {
      gap = std::max(gap, verts_face[kNumPoints + n + j].y() - verts_face[kNumPoints + j].y());
    }
    if (gap * m.tex.scale > 0.25) {
      std::vector<Eigen::Vector2d> ring = {verts_img[landmarks::kMouthCornerLeft]};
      for (size_t j = 0; j < n; ++j) ring.push_back(verts_img[kNumPoints + j]);
      ring.push_back(verts_img[landmarks::kMouthCornerRight]);
      for (size_t j = n; j-- > 0;) ring.push_back(verts_img[kNumPoints + n + j]);
      const std::vector<cv::Point2d> poly = ToCvAll(ring);
      CompositeInside(RigidLayer(m.images.cavity, image_from_tex),
                      internal::CatmullRom(poly, 6, true), poly, {}, 0, frame);
    }
  }

  // Motion blur: a line kernel along the image motion of the eye midpoint during the exposure.
  if (m.options.motion_blur > 0) {
    const double t = TimestampOf(k), half = 0.5 * m.options.motion_blur / m.options.fps;
    const Eigen::Vector2d d = HeadPoseAt(m, t + half).col(2) - HeadPoseAt(m, t - half).col(2);
    const double len = d.norm();
    if (len > 0.5) {
      const int side = 2 * static_cast<int>(std::ceil(len / 2)) + 1;
      cv::Mat kernel = cv::Mat::zeros(side, side, CV_32F);
      const int steps = 4 * side;
      for (int j = 0; j <= steps; ++j) {
        const Eigen::Vector2d q = (static_cast<double>(j) / steps - 0.5) * d;
        const double x = q.x() + side / 2, y = q.y() + side / 2;
        const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
        const double fx = x - x0, fy = y - y0;
        for (int dy = 0; dy <= 1; ++dy) {
          for (int dx = 0; dx <= 1; ++dx) {
            const int xx = std::clamp(x0 + dx, 0, side - 1), yy = std::clamp(y0 + dy, 0, side - 1);
            kernel.at<float>(yy, xx) += static_cast<float>((dx ? fx : 1 - fx) * (dy ? fy : 1 - fy));
          }
        }
      }
      kernel /= cv::sum(kernel)[0];
      cv::filter2D(frame, frame, -1, kernel, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
    }
  }

  // Lighting drift (a global gain and a horizontal gradient, both slowly varying) and sensor
  // noise, in one pass. The noise is Gaussian-like (Irwin-Hall sum of four uniforms from a
  // xorshift64 stream of its own per frame, so frames can be rendered in any order and fast).
  const double L = m.options.lighting_drift, sigma = m.options.noise_sigma;
  if (L > 0 || sigma > 0) {
    const double t = TimestampOf(k);
    const double gain = 1.0 + 0.15 * L * std::sin(2 * std::numbers::pi * t / 4.0 + m.light_phase[0]);
    const double grad = 0.2 * L * std::sin(2 * std::numbers::pi * t / 6.0 + m.light_phase[1]);
    std::vector<float> col(static_cast<size_t>(frame.cols));
    for (int x = 0; x < frame.cols; ++x) {
      col[static_cast<size_t>(x)] =
          static_cast<float>(gain * (1.0 + grad * (x - 0.5 * frame.cols) / frame.cols));
    }
    uint64_t state = internal::MixSeed(m.options.seed, 0x0015E000ULL + static_cast<uint64_t>(k)) | 1;
    // Per channel the sum of four 4-bit uniforms (16 random bits): mean 30, variance
    // 4 * (16^2 - 1) / 12 = 85, so the unit step is sigma / 9.2 grey levels.
    const float noise_scale = static_cast<float>(sigma / std::sqrt(85.0));
    for (int y = 0; y < frame.rows; ++y) {
      uchar* row = frame.ptr<uchar>(y);
      for (int x = 0; x < frame.cols; ++x) {
        const float g = col[static_cast<size_t>(x)];
        uint64_t r = 0;
        if (sigma > 0) {
          state ^= state << 13;
          state ^= state >> 7;
          state ^= state << 17;
          r = state;
        }
        for (int c = 0; c < 3; ++c) {
          float v = row[3 * x + c] * g;
          if (sigma > 0) {
            const uint64_t bits = r >> (16 * c);
            const int sum = static_cast<int>((bits & 0xF) + ((bits >> 4) & 0xF) +
                                             ((bits >> 8) & 0xF) + ((bits >> 12) & 0xF));
            v += static_cast<float>(sum - 30) * noise_scale;
          }
          row[3 * x + c] = cv::saturate_cast<uchar>(v);
        }
      }
    }
  }
  if (truth_in_image != nullptr) *truth_in_image = landmarks::Apply(image_from_face, face);
  return frame;
}

landmarks::ShapeSequence ClipGenerator::TruthSequence(const std::string& source) const {
  const Model& m = *model_;
  landmarks::ShapeSequence seq;
  seq.meta.source = source;
  seq.meta.fps = m.options.fps;
  seq.meta.width = m.options.width;
  seq.meta.height = m.options.height;
  seq.meta.coordinate_frame = "image";
  seq.meta.generator = "expcap synth";
  seq.meta.settings_json = ClipSettingsJson(m.person, m.options);
  for (int k = 0; k < m.options.frames; ++k) {
    landmarks::FrameRecord r;
    r.frame_index = k;
    r.timestamp_s = TimestampOf(k);
    r.success = true;
    r.confidence = 1.0;
    r.shape = TruthInImage(k);
    seq.frames.push_back(std::move(r));
  }
  return seq;
}

}  // namespace expcap::samples
