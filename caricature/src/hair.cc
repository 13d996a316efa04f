#include "expcap/caricature/hair.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include "expcap/capture/letterbox.h"

#include "expcap/base/error.h"
#include "expcap/landmarks/scheme.h"
#include "thin_plate_spline.h"

namespace expcap::caricature {
namespace {

using landmarks::Affine2d;
using landmarks::Part;
using landmarks::Shape;
using Vec = Eigen::Vector2d;

// Jaw and brow points: the contour the hair hangs from (paper 3.3: the hair follows the face
// contour onto the caricature).
std::vector<int> ControlIndices() {
  std::vector<int> idx;
  for (Part p : {Part::kJaw, Part::kBrowLeft, Part::kBrowRight}) {
    for (int i : landmarks::PartPoints(p)) idx.push_back(i);
  }
  return idx;
}

void RequireFinite(const Shape& s, const std::vector<int>& idx, const std::string& what) {
  for (int i : idx) {
    Require(s[i].allFinite(), what + ": point " + std::to_string(i) + " is not finite");
  }
}

cv::Mat Disc(double radius_px) {
  const int r = std::max(1, static_cast<int>(std::lround(radius_px)));
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
}

std::vector<cv::Point> ToPixels(const std::vector<Vec>& pts) {
  std::vector<cv::Point> out;
  out.reserve(pts.size());
  for (const Vec& p : pts) out.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
  return out;
}

// The kRegions features of each pixel of `bgr` (`px_per_iod` pixels per IOD): CIE Lab after a
// blur of smooth_radius (L weighted by lightness_weight, a and b as they are) and the local
// standard deviation of L within texture_radius, weighted by texture_weight (strands make hair
// rougher than skin of the same colour). Euclidean distance between features is what the rule
// compares.
using Feature = cv::Vec4f;
cv::Mat Features(const cv::Mat& bgr, double px_per_iod, const HairOptions& o) {
  cv::Mat f, lab, smooth;
  bgr.convertTo(f, CV_32FC3, 1.0 / 255.0);
  cv::cvtColor(f, lab, cv::COLOR_BGR2Lab);
  const double sigma = o.smooth_radius * px_per_iod, sigma_t = o.texture_radius * px_per_iod;
  if (sigma > 0.3) {
    cv::GaussianBlur(lab, smooth, cv::Size(0, 0), sigma);
  } else {
    smooth = lab;
  }
  // Texture: the local RMS of L's fine detail (L minus its blur at fine_radius), not L's local
  // standard deviation: strands are fine detail everywhere in the hair, while the edge between hair
  // and skin is fine detail only along the edge itself.
  cv::Mat l, fine, energy, mean_energy;
  cv::extractChannel(lab, l, 0);
  cv::GaussianBlur(l, fine, cv::Size(0, 0), std::max(0.5, o.fine_radius * px_per_iod));
  fine = l - fine;
  energy = fine.mul(fine);
  cv::GaussianBlur(energy, mean_energy, cv::Size(0, 0), std::max(0.5, sigma_t));
  cv::Mat out(bgr.size(), CV_32FC4);
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3f* c = smooth.ptr<cv::Vec3f>(y);
    const float* e = mean_energy.ptr<float>(y);
    Feature* q = out.ptr<Feature>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      const float sd = std::sqrt(std::max(0.0f, e[x]));
      q[x] = Feature(static_cast<float>(o.lightness_weight) * c[x][0], c[x][1], c[x][2],
                     static_cast<float>(o.texture_weight) * sd);
    }
  }
  return out;
}

// A few colour clusters of `samples` (Lloyd's k-means from a deterministic farthest-point start);
// clusters holding less than `min_share` of the samples are dropped, so a stray strand of hair in
// the background band or a brow in the skin does not become a class of its own.
std::vector<Feature> Clusters(const std::vector<Feature>& samples, int k, double min_share) {
  std::vector<Feature> c;
  if (samples.empty()) return c;
  Feature mean(0, 0, 0, 0);
  for (const Feature& p : samples) mean += p;
  mean *= 1.0f / static_cast<float>(samples.size());
  c.push_back(mean);
  std::vector<float> d(samples.size(), std::numeric_limits<float>::max());
  for (int j = 1; j < k; ++j) {
    size_t far = 0;
    for (size_t i = 0; i < samples.size(); ++i) {
      d[i] = std::min(d[i], static_cast<float>(cv::norm(samples[i] - c.back())));
      if (d[i] > d[far]) far = i;
    }
    c.push_back(samples[far]);
  }
  std::vector<int> count;
  for (int iter = 0; iter < 12; ++iter) {
    std::vector<cv::Vec4d> sum(c.size(), cv::Vec4d(0, 0, 0, 0));
    count.assign(c.size(), 0);
    for (const Feature& p : samples) {
      size_t best = 0;
      double bd = std::numeric_limits<double>::max();
      for (size_t j = 0; j < c.size(); ++j) {
        const double dj = cv::norm(p - c[j]);
        if (dj < bd) bd = dj, best = j;
      }
      sum[best] += cv::Vec4d(p[0], p[1], p[2], p[3]);
      ++count[best];
    }
    for (size_t j = 0; j < c.size(); ++j) {
      if (count[j] > 0) c[j] = Feature(sum[j] * (1.0 / count[j]));
    }
  }
  std::vector<Feature> kept;
  for (size_t j = 0; j < c.size(); ++j) {
    if (count[j] >= min_share * static_cast<double>(samples.size())) kept.push_back(c[j]);
  }
  return kept;
}

// Per pixel of `lab` (weighted Lab), the distance to the nearest of `centres` (max float if none).
cv::Mat NearestDistance(const cv::Mat& lab, const std::vector<Feature>& centres) {
  cv::Mat d(lab.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::max()));
  for (int y = 0; y < lab.rows; ++y) {
    const Feature* p = lab.ptr<Feature>(y);
    float* q = d.ptr<float>(y);
    for (int x = 0; x < lab.cols; ++x) {
      for (const Feature& c : centres) q[x] = std::min(q[x], static_cast<float>(cv::norm(p[x] - c)));
    }
  }
  return d;
}

// The kRegions rule (see hair.h): the hair of the head region as the pixels nearer the hair's
// colour clusters than the background's and the skin's. The hair's clusters are learned at the
// hairline found above the forehead (and the rim over the brows), then from the rim beside the
// temples where it looks like that hair; the hairline band joins `rim` as an anchor of the
// components kept. False when the photograph shows too little background outside the head to
// model it.
bool RegionsHair(const cv::Mat& image_bgr, const cv::Rect& picture, const cv::Mat& work,
                 const Affine2d& work_from_image, const cv::Mat& face_mask, const cv::Mat& skin_area,
                 const cv::Mat& skin, const cv::Mat& region, cv::Mat* rim, int brow_x0, int brow_x1,
                 const Vec& centre_work, double rx, double ry, const HairOptions& o, cv::Mat* hair) {
  const double u = o.work_iod_px;
  // Background samples from the photograph's border strips (top, left, right, inside the black
  // bars), each resampled to at most the work raster's resolution: memory and time bounded by the
  // strips, whatever the photograph's size.
  const double work_per_image = std::sqrt(std::abs(work_from_image.leftCols<2>().determinant()));
  const double s = std::min(1.0, work_per_image);
  if (picture.width < 8 || picture.height < 8) return false;
  const int band = std::max(2, static_cast<int>(std::lround(o.border_band * std::min(picture.width, picture.height))));
  const double grow = o.border_head_clearance;
  const cv::Rect strips[] = {
      {picture.x, picture.y, picture.width, band},
      {picture.x, picture.y + band, band, picture.height - band},
      {picture.x + picture.width - band, picture.y + band, band, picture.height - band}};
  std::vector<Feature> background;
  for (const cv::Rect& strip : strips) {
    cv::Mat small;
    if (s < 1) {
      cv::resize(image_bgr(strip), small, cv::Size(), s, s, cv::INTER_AREA);
    } else {
      small = image_bgr(strip);
    }
    if (small.empty()) continue;
    const double sx = static_cast<double>(strip.width) / small.cols, sy = static_cast<double>(strip.height) / small.rows;
    const cv::Mat feats = Features(small, u / work_per_image / std::max(sx, sy), o);
    const int stride = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(small.total()) / 3000.0)));
    for (int y = 0; y < small.rows; y += stride) {
      for (int x = 0; x < small.cols; x += stride) {
        const Vec in_image(strip.x + (x + 0.5) * sx, strip.y + (y + 0.5) * sy);
        const Vec w = landmarks::Apply(work_from_image, in_image);
        // The sides only down to about the mouth: below it they show the shoulders.
        if (&strip != &strips[0] && w.y() > centre_work.y() + 0.5 * ry * u) continue;
        const double ex = (w.x() - centre_work.x()) / (grow * rx * u), ey = (w.y() - centre_work.y()) / (grow * ry * u);
        if (ex * ex + ey * ey <= 1) continue;  // the head itself (hair may reach the border)
        background.push_back(feats.at<Feature>(y, x));
      }
    }
  }
  if (static_cast<int>(background.size()) < o.min_background_samples) return false;
  std::vector<Feature> bg = Clusters(background, 6, 0.02);

  const cv::Mat lab = Features(work, u, o);
  // Skin: the classified skin inside the face outline away from the brows, eyes, nostrils and lips
  // (brows share brown hair's colour; the rest is not skin either).
  std::vector<Feature> skin_samples;
  for (int y = 0; y < work.rows; ++y) {
    for (int x = 0; x < work.cols; ++x) {
      if (skin_area.at<uint8_t>(y, x) && skin.at<uint8_t>(y, x)) skin_samples.push_back(lab.at<Feature>(y, x));
    }
  }
  if (skin_samples.size() < 50) {
    skin_samples.clear();
    for (int y = 0; y < work.rows; ++y) {
      for (int x = 0; x < work.cols; ++x) {
        if (face_mask.at<uint8_t>(y, x)) skin_samples.push_back(lab.at<Feature>(y, x));
      }
    }
  }
  std::vector<Feature> sk = Clusters(skin_samples, 2, 0.15);
  cv::Mat d_bg = NearestDistance(lab, bg);
  // The background grown inwards: the border's shades change towards the head (vignetting, a
  // shadow, a room's corner), so the pixels of the head region farther than
  // `background_clearance` IOD from the face outline and within seed_distance of the background
  // join its samples, twice; the wall next to the head is then modelled by its own shade. Hair
  // there is of other colours (or not separable by colour at all).
  {
    cv::Mat not_face, from_face;
    cv::bitwise_not(face_mask, not_face);
    cv::distanceTransform(not_face, from_face, cv::DIST_L2, 3);
    const float clearance = static_cast<float>(o.background_clearance * u);
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<Feature> grown = background;
      for (int y = 0; y < work.rows; y += 2) {
        for (int x = 0; x < work.cols; x += 2) {
          if (region.at<uint8_t>(y, x) && from_face.at<float>(y, x) > clearance &&
              d_bg.at<float>(y, x) < o.seed_distance) {
            grown.push_back(lab.at<Feature>(y, x));
          }
        }
      }
      bg = Clusters(grown, 6, 0.02);
      d_bg = NearestDistance(lab, bg);
    }
  }
  cv::Mat d_skin = NearestDistance(lab, sk);
  auto is_seed = [&](int y, int x) {
    return region.at<uint8_t>(y, x) && d_bg.at<float>(y, x) > o.seed_distance &&
           d_skin.at<float>(y, x) > o.seed_distance;
  };
  // The hairline: in every column over the brows, going up from the face outline, the first pixel
  // that is far from the skin and differs by more than seed_distance from the pixel
  // `hairline_step` IOD below it (forehead skin shades smoothly, even where a highlight takes it
  // away from the skin's clusters; the hairline is an edge). Within `hairline_band` IOD above it
  // hair is surest: the rim band stops short of a high forehead's hairline, and beside the temples
  // it reaches the background, whose shade next to the head (vignetting, a shadow, a lit corner)
  // may be far from the border's.
  cv::Mat hairline(work.size(), CV_8U, cv::Scalar(0)), forehead(work.size(), CV_8U, cv::Scalar(0));
  const int step = std::max(1, static_cast<int>(std::lround(o.hairline_step * u)));
  const int band_px = std::max(1, static_cast<int>(std::lround(o.hairline_band * u)));
  const int reach = static_cast<int>(std::lround(o.hairline_reach * u));
  for (int x = std::max(0, brow_x0); x <= std::min(work.cols - 1, brow_x1); ++x) {
    int top = -1;
    for (int y = 0; y < work.rows; ++y) {
      if (face_mask.at<uint8_t>(y, x)) {
        top = y;
        break;
      }
    }
    if (top < 0) continue;
    for (int y = top - 1; y >= std::max(0, top - reach); --y) {
      if (!region.at<uint8_t>(y, x)) break;
      const int below = std::min(top, y + step);
      if (d_skin.at<float>(y, x) <= o.seed_distance ||
          (y < top - 1 && cv::norm(lab.at<Feature>(y, x) - lab.at<Feature>(below, x)) <= o.seed_distance)) {
        continue;
      }
      // The band ends at the next edge (short hair's top against the background): its pixels stay
      // within seed_distance of the hair a step above the hairline.
      const Feature inside = lab.at<Feature>(std::max(0, y - step), x);
      for (int yy = y; yy >= std::max(0, y - band_px); --yy) {
        if (!region.at<uint8_t>(yy, x) ||
            (yy < y - step && cv::norm(lab.at<Feature>(yy, x) - inside) > o.seed_distance)) {
          break;
        }
        hairline.at<uint8_t>(yy, x) = 255;
      }
      for (int yy = y + 1; yy < top; ++yy) forehead.at<uint8_t>(yy, x) = 255;
      break;
    }
  }
  // The forehead the walks crossed is skin too, lit otherwise than the cheeks (from above, a
  // highlight): the skin's colours are learned again with it, so the forehead next to the hairline
  // is not taken for hair. Only its smooth pixels (texture at most twice the skin's): a fringe of
  // hair of the skin's colour is crossed too, but strands are rough.
  float smooth_below = 0;
  for (const Feature& c : sk) smooth_below = std::max(smooth_below, 2.0f * c[3]);
  if (cv::countNonZero(forehead) > 0) {
    for (int y = 0; y < work.rows; ++y) {
      for (int x = 0; x < work.cols; ++x) {
        if (forehead.at<uint8_t>(y, x) && lab.at<Feature>(y, x)[3] <= smooth_below) {
          skin_samples.push_back(lab.at<Feature>(y, x));
        }
      }
    }
    sk = Clusters(skin_samples, 3, 0.1);
    d_skin = NearestDistance(lab, sk);
  }
  // Hair seeds: far from the background and from the skin, at the hairline and on the rim over the
  // brows; on the whole rim only when these show too few (no hair on top: a bald head, a scarf;
  // hair hanging from the sides).
  const double min_seeds = std::max(1.0, o.min_hair_seeds * u * u);
  std::vector<Feature> seeds;
  for (int y = 0; y < work.rows; ++y) {
    for (int x = 0; x < work.cols; ++x) {
      const bool over_brows = x >= brow_x0 && x <= brow_x1 && rim->at<uint8_t>(y, x);
      if ((hairline.at<uint8_t>(y, x) || over_brows) && is_seed(y, x)) seeds.push_back(lab.at<Feature>(y, x));
    }
  }
  if (static_cast<double>(seeds.size()) >= min_seeds) {
    // The rest of the rim (beside the temples: hair hanging down, or the background next to the
    // head) adds the seeds nearer the hairline's colours than the background's.
    const std::vector<Feature> top = Clusters(seeds, 3, 0.05);
    for (int y = 0; y < work.rows; ++y) {
      for (int x = 0; x < work.cols; ++x) {
        const bool over_brows = x >= brow_x0 && x <= brow_x1;
        if (over_brows || !rim->at<uint8_t>(y, x) || !is_seed(y, x)) continue;
        const Feature& f = lab.at<Feature>(y, x);
        double nearest = std::numeric_limits<double>::max();
        for (const Feature& c : top) nearest = std::min(nearest, cv::norm(f - c));
        if (nearest < d_bg.at<float>(y, x)) seeds.push_back(f);
      }
    }
  } else {
    seeds.clear();
    for (int y = 0; y < work.rows; ++y) {
      for (int x = 0; x < work.cols; ++x) {
        if ((rim->at<uint8_t>(y, x) || hairline.at<uint8_t>(y, x)) && is_seed(y, x)) {
          seeds.push_back(lab.at<Feature>(y, x));
        }
      }
    }
  }
  // Hair found at the hairline anchors it as the rim does (a component kept must touch either).
  *rim |= hairline & region;
  hair->setTo(0);
  if (static_cast<double>(seeds.size()) < min_seeds) return true;  // no hair
  const std::vector<Feature> hc = Clusters(seeds, 3, 0.05);
  const cv::Mat d_hair = NearestDistance(lab, hc);
  for (int y = 0; y < work.rows; ++y) {
    for (int x = 0; x < work.cols; ++x) {
      const float dh = d_hair.at<float>(y, x);
      if (region.at<uint8_t>(y, x) && dh < d_bg.at<float>(y, x) && dh < d_skin.at<float>(y, x)) {
        hair->at<uint8_t>(y, x) = 255;
      }
    }
  }
  return true;
}

}  // namespace

void HairOptions::Check() const {
  auto positive = [](double v, const char* name, double hi) {
    Require(std::isfinite(v) && v > 0 && v <= hi,
            std::string("hair options: ") + name + " must be in (0, " + std::to_string(hi) + "]");
  };
  positive(work_iod_px, "work_iod_px", 1000);
  Require(work_iod_px >= 16, "hair options: work_iod_px must be at least 16");
  Require(std::isfinite(head_centre_y) && std::abs(head_centre_y) <= 3,
          "hair options: head_centre_y must be within +-3 IOD");
  Require(std::isfinite(side_margin) && side_margin >= 0 && side_margin <= 4,
          "hair options: side_margin must be in [0, 4] IOD");
  positive(head_half_height, "head_half_height", 6);
  Require(std::isfinite(brow_clearance) && brow_clearance >= 0 && brow_clearance <= 1,
          "hair options: brow_clearance must be in [0, 1] IOD");
  Require(std::isfinite(dark_fraction) && dark_fraction > 0 && dark_fraction <= 1.5,
          "hair options: dark_fraction must be in (0, 1.5]");
  Require(std::isfinite(open_radius) && open_radius >= 0 && open_radius <= 0.5,
          "hair options: open_radius must be in [0, 0.5] IOD");
  Require(std::isfinite(close_radius) && close_radius >= 0 && close_radius <= 0.5,
          "hair options: close_radius must be in [0, 0.5] IOD");
  Require(std::isfinite(rim_below_eyes) && std::abs(rim_below_eyes) <= 3,
          "hair options: rim_below_eyes must be within +-3 IOD");
  positive(rim_width, "rim_width", 2);
  Require(std::isfinite(min_area) && min_area >= 0 && min_area <= 10,
          "hair options: min_area must be in [0, 10] IOD^2");
  Require(std::isfinite(skin_luma_tolerance) && skin_luma_tolerance > 0 && skin_luma_tolerance <= 1,
          "hair options: skin_luma_tolerance must be in (0, 1]");
  Require(colour_iterations >= 1 && colour_iterations <= 20, "hair options: colour_iterations must be 1..20");
  Require(std::isfinite(border_band) && border_band > 0 && border_band <= 0.25,
          "hair options: border_band must be in (0, 0.25]");
  Require(std::isfinite(border_head_clearance) && border_head_clearance >= 1 && border_head_clearance <= 3,
          "hair options: border_head_clearance must be in [1, 3]");
  Require(min_background_samples >= 10 && min_background_samples <= 1000000,
          "hair options: min_background_samples must be in [10, 1e6]");
  Require(std::isfinite(lightness_weight) && lightness_weight >= 0 && lightness_weight <= 4,
          "hair options: lightness_weight must be in [0, 4]");
  Require(std::isfinite(smooth_radius) && smooth_radius >= 0 && smooth_radius <= 0.5,
          "hair options: smooth_radius must be in [0, 0.5] IOD");
  Require(std::isfinite(texture_radius) && texture_radius > 0 && texture_radius <= 0.5,
          "hair options: texture_radius must be in (0, 0.5] IOD");
  Require(std::isfinite(fine_radius) && fine_radius > 0 && fine_radius <= 0.5,
          "hair options: fine_radius must be in (0, 0.5] IOD");
  Require(std::isfinite(texture_weight) && texture_weight >= 0 && texture_weight <= 10,
          "hair options: texture_weight must be in [0, 10]");
  Require(std::isfinite(seed_distance) && seed_distance > 0 && seed_distance <= 200,
          "hair options: seed_distance must be in (0, 200] Lab units");
  positive(hairline_step, "hairline_step", 0.5);
  positive(background_clearance, "background_clearance", 4);
  positive(hairline_band, "hairline_band", 1);
  positive(hairline_reach, "hairline_reach", 4);
  Require(std::isfinite(min_hair_seeds) && min_hair_seeds >= 0 && min_hair_seeds <= 10,
          "hair options: min_hair_seeds must be in [0, 10] IOD^2");
  skin.Check();
}

void HairWarpOptions::Check() const {
  Require(std::isfinite(regularization) && regularization >= 0 && regularization <= 100,
          "hair warp: regularization must be in [0, 100]");
  Require(grid_step >= 1 && grid_step <= 64, "hair warp: grid_step must be 1..64 pixels");
}

HairLayer ExtractHair(const cv::Mat& image_bgr, const Shape& face, const HairOptions& o) {
  o.Check();
  Require(!image_bgr.empty() && image_bgr.type() == CV_8UC3,
          "hair extraction: expected a non-empty 8-bit BGR image");
  std::vector<int> needed = ControlIndices();
  needed.push_back(landmarks::kOuterEyeCornerLeft);
  needed.push_back(landmarks::kOuterEyeCornerRight);
  RequireFinite(face, needed, "hair extraction");
  const Vec eye_l = face[landmarks::kOuterEyeCornerLeft], eye_r = face[landmarks::kOuterEyeCornerRight];
  const double iod = (eye_r - eye_l).norm();
  Require(iod >= 8, "hair extraction: the face is too small (IOD " + std::to_string(iod) +
                        " px, at least 8 needed)");

  // Face frame: origin between the outer eye corners, x towards the image-right eye, y down the
  // face, unit IOD. Work raster = that frame scaled by work_iod_px and shifted so the head region
  // fits.
  const Vec ex = (eye_r - eye_l) / iod, ey(-ex.y(), ex.x());
  const Vec origin = (eye_l + eye_r) / 2;
  auto to_face = [&](const Vec& p) { return Vec((p - origin).dot(ex) / iod, (p - origin).dot(ey) / iod); };
  double jaw_half = 0;
  for (int i : landmarks::PartPoints(Part::kJaw)) jaw_half = std::max(jaw_half, std::abs(to_face(face[i]).x()));
  const double rx = jaw_half + o.side_margin, ry = o.head_half_height;
  const double u = o.work_iod_px;
  const double x0 = -rx - 0.1, y0 = o.head_centre_y - ry - 0.1;
  const cv::Size work_size(static_cast<int>(std::ceil((2 * rx + 0.2) * u)),
                           static_cast<int>(std::ceil((2 * ry + 0.2) * u)));
  // work = u * (face - (x0, y0)); face = R^T (image - origin) / iod.
  Affine2d work_from_image;
  work_from_image.row(0) << u * ex.x() / iod, u * ex.y() / iod, 0;
  work_from_image.row(1) << u * ey.x() / iod, u * ey.y() / iod, 0;
  work_from_image.col(2) = -work_from_image.leftCols<2>() * origin - u * Vec(x0, y0);
  auto to_work = [&](const Vec& p) { return landmarks::Apply(work_from_image, p); };

  cv::Mat work;
  cv::Mat m(2, 3, CV_64F);
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) m.at<double>(r, c) = work_from_image(r, c);
  }
  cv::warpAffine(image_bgr, work, m, work_size, cv::INTER_AREA, cv::BORDER_REPLICATE);
  // Pixels that came from outside the photograph's picture are never hair: neither the border
  // replicated nor black bars around the picture (a portrait video letterboxed into a landscape
  // frame), dark and next to the head.
  const cv::Rect picture = capture::PictureArea(image_bgr);
  cv::Mat picture_mask(image_bgr.size(), CV_8U, cv::Scalar(0));
  picture_mask(picture).setTo(255);
  cv::Mat inside_photo;
  cv::warpAffine(picture_mask, inside_photo, m, work_size,
                 cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));

  // Face outline: the jaw, then the brows from image-right to image-left lifted by the clearance.
  std::vector<Vec> outline;
  for (int i : landmarks::PartPoints(Part::kJaw)) outline.push_back(to_work(face[i]));
  std::vector<int> brows;
  for (Part p : {Part::kBrowRight, Part::kBrowLeft}) {
    const auto idx = landmarks::PartPoints(p);
    brows.insert(brows.end(), idx.begin(), idx.end());
  }
  std::sort(brows.begin(), brows.end(), [&](int a, int b) { return to_face(face[a]).x() > to_face(face[b]).x(); });
  for (int i : brows) outline.push_back(to_work(face[i]) - Vec(0, o.brow_clearance * u));
  const std::vector<cv::Point> outline_px = ToPixels(outline);
  cv::Mat face_mask(work_size, CV_8U, cv::Scalar(0));
  cv::fillPoly(face_mask, std::vector<std::vector<cv::Point>>{outline_px}, cv::Scalar(255));

  // The person's skin colour, learned inside the face outline; the generic prior if that fails
  // (a face too small or too dark to learn from).
  std::vector<cv::Point2f> polygon;
  for (const Vec& p : outline) polygon.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  capture::SkinModel skin_model = capture::SkinModel::Generic();
  try {
    skin_model = capture::SkinModel::LearnFromPolygon(work, polygon, o.skin);
  } catch (const Error&) {
    // keep the generic prior
  }
  const cv::Mat skin = capture::ClassifySkin(work, skin_model);

  cv::Mat ycrcb, luma;
  cv::cvtColor(work, ycrcb, cv::COLOR_BGR2YCrCb);
  cv::extractChannel(ycrcb, luma, 0);
  // Median luma of the skin inside the face: the reference "hair is darker than this".
  std::vector<uint8_t> skin_luma;
  for (int y = 0; y < work.rows; ++y) {
    for (int x = 0; x < work.cols; ++x) {
      if (face_mask.at<uint8_t>(y, x) && skin.at<uint8_t>(y, x)) skin_luma.push_back(luma.at<uint8_t>(y, x));
    }
  }
  double reference = 0;
  if (!skin_luma.empty()) {
    std::nth_element(skin_luma.begin(), skin_luma.begin() + static_cast<long>(skin_luma.size() / 2), skin_luma.end());
    reference = skin_luma[skin_luma.size() / 2];
  } else {
    reference = cv::mean(luma, face_mask)[0];
  }
  const double dark_below = o.dark_fraction * reference;

  cv::Mat region(work_size, CV_8U, cv::Scalar(0));
  const Vec centre_work = u * (Vec(0, o.head_centre_y) - Vec(x0, y0));
  cv::ellipse(region, cv::Point(static_cast<int>(std::lround(centre_work.x())), static_cast<int>(std::lround(centre_work.y()))),
              cv::Size(static_cast<int>(std::lround(rx * u)), static_cast<int>(std::lround(ry * u))), 0, 0, 360,
              cv::Scalar(255), cv::FILLED);
  region.setTo(0, face_mask);
  region &= inside_photo;

  // The upper rim of the face (a band around the outline above rim_below_eyes): hair hangs from
  // it; kRegions learns the hair's colours there, every rule keeps the components touching it.
  cv::Mat rim;
  cv::dilate(face_mask, rim, Disc(o.rim_width * u));
  rim.setTo(0, face_mask);
  const int rim_bottom = std::clamp(static_cast<int>(std::lround(u * (o.rim_below_eyes - y0))), 0, work.rows);
  if (rim_bottom < work.rows) rim.rowRange(rim_bottom, work.rows).setTo(0);

  cv::Mat hair(work_size, CV_8U, cv::Scalar(0));
  HairRule rule = o.rule;
  if (rule == HairRule::kRegions) {
    // Where the face shows skin: the face outline without the features.
    cv::Mat features(work_size, CV_8U, cv::Scalar(0));
    auto polygon_of = [&](Part part) {
      std::vector<Vec> pts;
      for (int i : landmarks::PartPoints(part)) pts.push_back(to_work(face[i]));
      return ToPixels(pts);
    };
    for (Part part : {Part::kEyeLeft, Part::kEyeRight, Part::kMouth}) {
      cv::fillPoly(features, std::vector<std::vector<cv::Point>>{polygon_of(part)}, cv::Scalar(255));
    }
    for (Part part : {Part::kBrowLeft, Part::kBrowRight, Part::kNose}) {
      cv::polylines(features, std::vector<std::vector<cv::Point>>{polygon_of(part)}, false, cv::Scalar(255),
                    std::max(1, static_cast<int>(std::lround(0.12 * u))));
    }
    cv::dilate(features, features, Disc(0.08 * u));
    cv::Mat skin_area = face_mask.clone();
    skin_area.setTo(0, features);
    int brow_x0 = work.cols, brow_x1 = -1;
    for (Part part : {Part::kBrowLeft, Part::kBrowRight}) {
      for (int i : landmarks::PartPoints(part)) {
        const double bx = to_work(face[i]).x();
        brow_x0 = std::min(brow_x0, static_cast<int>(std::floor(bx)));
        brow_x1 = std::max(brow_x1, static_cast<int>(std::ceil(bx)));
      }
    }
    if (!RegionsHair(image_bgr, picture, work, work_from_image, face_mask, skin_area, skin, region,
                     &rim, brow_x0, brow_x1, centre_work, rx, ry, o, &hair)) {
      rule = HairRule::kDark;  // too few background pixels to model (a close-up)
    }
  }
  if (rule != HairRule::kRegions) {
    const bool grabcut = rule == HairRule::kGrabCut;
    for (int y = 0; y < work.rows; ++y) {
      const uint8_t* r = region.ptr<uint8_t>(y);
      const uint8_t* sk = skin.ptr<uint8_t>(y);
      const uint8_t* l = luma.ptr<uint8_t>(y);
      uint8_t* h = hair.ptr<uint8_t>(y);
      for (int x = 0; x < work.cols; ++x) {
        // kGrabCut's candidates: non-skin, or skin-coloured of clearly other brightness than the
        // skin (brown or blond hair has skin's chroma). kDark: darkness alone; the reference luma
        // comes from the classified skin inside the face.
        const bool other_luma = std::abs(l[x] - reference) > o.skin_luma_tolerance * reference;
        h[x] = (r[x] && (grabcut ? (!sk[x] || other_luma) : l[x] < dark_below)) ? 255 : 0;
      }
    }
  }
  if (rule == HairRule::kGrabCut && cv::countNonZero(hair) > 0) {
    // GrabCut (Rother et al. 2004): colour mixtures of hair and background with a smoothness
    // term. Certain background: outside the head region and inside the face outline; probable
    // hair: the candidates; probable background: the rest of the region (skin: forehead, ears).
    cv::Mat gc(work_size, CV_8U, cv::Scalar(cv::GC_BGD));
    gc.setTo(cv::GC_PR_BGD, region);
    gc.setTo(cv::GC_PR_FGD, hair);
    cv::Mat bgd_model, fgd_model;
    cv::grabCut(work, gc, cv::Rect(), bgd_model, fgd_model, o.colour_iterations, cv::GC_INIT_WITH_MASK);
    hair = (gc == cv::GC_FGD) | (gc == cv::GC_PR_FGD);
  }
  if (o.open_radius > 0) cv::morphologyEx(hair, hair, cv::MORPH_OPEN, Disc(o.open_radius * u));
  if (o.close_radius > 0) cv::morphologyEx(hair, hair, cv::MORPH_CLOSE, Disc(o.close_radius * u));
  hair &= region;

  // Components touching the upper rim of the face, and large enough.
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(hair, labels, stats, centroids, 8, CV_32S);
  std::vector<uint8_t> keep(static_cast<size_t>(n), 0);
  for (int y = 0; y < work.rows; ++y) {
    const int* lab = labels.ptr<int>(y);
    const uint8_t* rr = rim.ptr<uint8_t>(y);
    for (int x = 0; x < work.cols; ++x) {
      if (lab[x] > 0 && rr[x]) keep[static_cast<size_t>(lab[x])] = 1;
    }
  }
  const double min_px = o.min_area * u * u;
  for (int k = 1; k < n; ++k) {
    if (stats.at<int>(k, cv::CC_STAT_AREA) < min_px) keep[static_cast<size_t>(k)] = 0;
  }
  cv::Mat out(work_size, CV_8U, cv::Scalar(0));
  for (int y = 0; y < work.rows; ++y) {
    const int* lab = labels.ptr<int>(y);
    uint8_t* q = out.ptr<uint8_t>(y);
    for (int x = 0; x < work.cols; ++x) q[x] = keep[static_cast<size_t>(lab[x])] ? 255 : 0;
  }
  // Holes inside the hair smaller than the clean-up scale are closed; a smooth outline for drawing.
  cv::GaussianBlur(out, out, cv::Size(0, 0), std::max(0.5, 0.012 * u));
  cv::threshold(out, out, 127, 255, cv::THRESH_BINARY);
  out &= region;

  HairLayer layer;
  layer.mask = out;
  layer.shape_from_mask = landmarks::Inverse(work_from_image);
  return layer;
}

HairLayer WarpHair(const HairLayer& hair, const Shape& from_face, const Shape& to_face,
                   const HairWarpOptions& o) {
  o.Check();
  hair.Check();
  const std::vector<int> idx = ControlIndices();
  RequireFinite(from_face, idx, "hair warp (input face)");
  RequireFinite(to_face, idx, "hair warp (caricature)");
  std::vector<Vec> from, to;
  for (int i : idx) {
    from.push_back(from_face[i]);
    to.push_back(to_face[i]);
  }
  const internal::ThinPlateSpline forward(from, to, o.regularization);
  const internal::ThinPlateSpline backward(to, from, o.regularization);

  // Output resolution: the source's mask pixels per face size, carried over by the size ratio of
  // the two control point sets.
  auto rms_radius = [](const std::vector<Vec>& pts) {
    Vec mean = Vec::Zero();
    for (const Vec& p : pts) mean += p;
    mean /= static_cast<double>(pts.size());
    double s = 0;
    for (const Vec& p : pts) s += (p - mean).squaredNorm();
    return std::sqrt(s / static_cast<double>(pts.size()));
  };
  const double src_px = std::sqrt(std::abs(hair.shape_from_mask.leftCols<2>().determinant()));
  const double dst_px = src_px * rms_radius(to) / rms_radius(from);  // to-frame units per pixel
  Require(std::isfinite(dst_px) && dst_px > 0, "hair warp: degenerate face size");

  // Where the hair lands: its outline mapped forward, padded.
  cv::Mat binary = hair.mask > 127;
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(binary.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  HairLayer out;
  if (contours.empty()) {
    out.mask = cv::Mat(1, 1, CV_8U, cv::Scalar(0));
    out.shape_from_mask << dst_px, 0, to_face[idx[0]].x(), 0, dst_px, to_face[idx[0]].y();
    return out;
  }
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const auto& c : contours) {
    for (const cv::Point& p : c) {
      const Vec q = forward(landmarks::Apply(hair.shape_from_mask, Vec(p.x, p.y)));
      x0 = std::min(x0, q.x());
      y0 = std::min(y0, q.y());
      x1 = std::max(x1, q.x());
      y1 = std::max(y1, q.y());
    }
  }
  const double pad = 0.1 * std::max(x1 - x0, y1 - y0) + 4 * dst_px;
  x0 -= pad;
  y0 -= pad;
  x1 += pad;
  y1 += pad;
  const int w = static_cast<int>(std::ceil((x1 - x0) / dst_px)) + 1;
  const int h = static_cast<int>(std::ceil((y1 - y0) / dst_px)) + 1;
  Require(w > 0 && h > 0 && static_cast<double>(w) * h < 64e6, "hair warp: the warped hair is implausibly large");
  out.shape_from_mask << dst_px, 0, x0, 0, dst_px, y0;
  const Affine2d mask_from_source_shape = landmarks::Inverse(hair.shape_from_mask);

  // Backward map on a coarse grid (exact at grid nodes), bilinear in between.
  const int step = o.grid_step;
  const int gw = (w + step - 1) / step + 1, gh = (h + step - 1) / step + 1;
  cv::Mat gx(gh, gw, CV_32F), gy(gh, gw, CV_32F);
  for (int j = 0; j < gh; ++j) {
    for (int i = 0; i < gw; ++i) {
      const Vec dst(x0 + i * step * dst_px, y0 + j * step * dst_px);
      const Vec src = landmarks::Apply(mask_from_source_shape, backward(dst));
      gx.at<float>(j, i) = static_cast<float>(src.x());
      gy.at<float>(j, i) = static_cast<float>(src.y());
    }
  }
  // Grid node (i, j) sits at output pixel (i * step, j * step): resizing with aligned corners.
  cv::Mat map_x(h, w, CV_32F), map_y(h, w, CV_32F);
  for (int y = 0; y < h; ++y) {
    const double fy = static_cast<double>(y) / step;
    const int j = std::min(static_cast<int>(fy), gh - 2);
    const float ty = static_cast<float>(fy - j);
    float* mx = map_x.ptr<float>(y);
    float* my = map_y.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      const double fx = static_cast<double>(x) / step;
      const int i = std::min(static_cast<int>(fx), gw - 2);
      const float tx = static_cast<float>(fx - i);
      auto lerp = [&](const cv::Mat& g) {
        const float a = g.at<float>(j, i) * (1 - tx) + g.at<float>(j, i + 1) * tx;
        const float b = g.at<float>(j + 1, i) * (1 - tx) + g.at<float>(j + 1, i + 1) * tx;
        return a * (1 - ty) + b * ty;
      };
      mx[x] = lerp(gx);
      my[x] = lerp(gy);
    }
  }
  cv::Mat warped;
  cv::remap(hair.mask, warped, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::threshold(warped, out.mask, 127, 255, cv::THRESH_BINARY);
  return out;
}

}  // namespace expcap::caricature
