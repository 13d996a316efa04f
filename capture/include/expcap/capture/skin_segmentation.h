// Colour-based face segmentation, paper 6.1 step 1 ("facial area is separated from background
// using color information"). A skin-colour model in the chroma plane of YCrCb (Cr, Cb: 8-bit
// values as OpenCV computes them, luma ignored apart from rejecting very dark/bright pixels) is
// learned from the person's own face in the first frame, or taken from a generic prior; each frame
// is then classified at reduced resolution, cleaned up morphologically, reduced to the face's
// connected component and its holes (eyes, mouth, brows) filled.
//
// Thread-safety: SkinModel is an immutable value, safe to share between threads; SegmentFace is a
// free function without shared state.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

namespace expcap::capture {

struct SkinModelOptions {
  // Pixels are learned only from the central part of the given box (this fraction of its width
  // and height, shifted down by `inner_shift_down` of the height), so hair, background and ears at
  // the box border do not enter the model.
  double inner_fraction = 0.6;
  double inner_shift_down = 0.05;
  // Luma range (0..255) outside which chroma is unreliable (shadows, highlights); such pixels are
  // neither learned nor classified as skin.
  int min_luma = 35;
  int max_luma = 250;
  // Robust fit: pixels beyond `trim_mahalanobis` (Mahalanobis distance, in standard deviations)
  // of the current Gaussian are dropped and the fit repeated `trim_iterations` times, which
  // removes eyes, brows, lips and teeth from a face region.
  double trim_mahalanobis = 2.5;
  int trim_iterations = 3;
  // Lower bound on each chroma standard deviation (8-bit units), so a very uniform face (or a
  // generated one) still tolerates shading and compression noise.
  double min_sigma = 4.0;
  // Classification threshold: a pixel is skin when its Mahalanobis distance is below this.
  double accept_mahalanobis = 3.0;
  // At least this many usable pixels are needed to learn a model; fewer is an Error.
  int min_pixels = 50;
  void Check() const;  // Throws expcap::Error naming the offending field.
};

// A Gaussian in (Cr, Cb), turned into a 256x256 lookup table for classification.
class SkinModel {
 public:
  // A generic skin prior (Gaussian around Cr~153, Cb~105, covering common skin tones
  // under white-ish light); for when no face region is known.
  static SkinModel Generic();
  // Learns from the pixels of `bgr` (8-bit BGR) inside the inner part of `face_box_in_image`
  // (pixels). Throws expcap::Error if the box misses the image or holds too few usable pixels.
  static SkinModel Learn(const cv::Mat& bgr, const cv::Rect& face_box_in_image,
                         const SkinModelOptions& options = {});
  // Learns from the pixels inside a polygon (pixels, e.g. the jaw contour closed over the brows),
  // shrunk towards its centroid by `options.inner_fraction` to stay clear of hair and background.
  static SkinModel LearnFromPolygon(const cv::Mat& bgr,
                                    const std::vector<cv::Point2f>& face_polygon_in_image,
                                    const SkinModelOptions& options = {});

  // A model from given Gaussian parameters: chroma mean (Cr, Cb) and covariance (8-bit units),
  // accept threshold (Mahalanobis distance) and luma range. Throws expcap::Error if the
  // covariance is not symmetric positive definite or a value is out of range.
  static SkinModel FromGaussian(const cv::Vec2d& mean, const cv::Matx22d& covariance,
                                double accept_mahalanobis = 3.0, int min_luma = 35,
                                int max_luma = 250);

  // Chroma mean (Cr, Cb) and 2x2 covariance, 8-bit units.
  const cv::Vec2d& mean() const { return mean_; }
  const cv::Matx22d& covariance() const { return covariance_; }
  // Squared Mahalanobis distance of a chroma value from the model.
  double Mahalanobis2(double cr, double cb) const;
  // 256x256 CV_8U table indexed [Cr][Cb]: 255 = skin, 0 = not.
  const cv::Mat& lut() const { return lut_; }
  int min_luma() const { return min_luma_; }
  int max_luma() const { return max_luma_; }

 private:
  SkinModel(const cv::Vec2d& mean, const cv::Matx22d& covariance, double accept_mahalanobis,
            int min_luma, int max_luma);
  cv::Vec2d mean_;
  cv::Matx22d covariance_;
  cv::Matx22d inverse_covariance_;
  int min_luma_ = 0, max_luma_ = 255;
  cv::Mat lut_;
};

struct SegmentOptions {
  // Classification runs on a copy reduced by the smallest integer factor that brings the longer
  // side to at most this (pixels); the mask is scaled back to the frame size. With 160, a
  // 512x512 real frame takes ~1-1.4 ms of CPU (bench/dlib_bench.cc).
  int work_max_side = 160;
  // Morphological opening then closing radius, in pixels of the reduced image.
  int open_radius = 1;
  int close_radius = 2;
  // A component smaller than this fraction of the frame is not a face (face_present false).
  double min_face_fraction = 0.01;
  // With a previous box, the chosen component is the one with the largest overlap with it
  // (grown by this fraction of its size on each side); without one, the largest component.
  double previous_box_margin = 0.25;
  // With a previous box, skin outside that box grown by `restrict_margin` of its size on each
  // side is ignored (the face cannot have moved further in one frame).
  bool restrict_to_previous = true;
  double restrict_margin = 0.6;
  bool fill_holes = true;
  // Replace the face component by its convex hull: closes notches where eyes, an open mouth or
  // shadow meet the face outline (the face is nearly convex), at the price of including skin
  // between face and a raised hand or the neck.
  bool convex_hull = true;
  void Check() const;  // Throws expcap::Error naming the offending field.
};

struct FaceMask {
  cv::Mat mask;                 // CV_8U, frame size, 255 = face (holes filled), 0 = not
  cv::Rect box;                 // bounding box of `mask` in image pixels; empty if no face
  double skin_fraction = 0.0;   // fraction of the frame's pixels covered by the face mask, 0..1
  bool face_present = false;    // a component of at least min_face_fraction was found
};

// Segments the face in an 8-bit BGR frame. `previous_box_in_image` (pixels), when given, picks
// the component near it (a tracker passes the last frame's box); when no skin component overlaps
// it, the face is reported absent. Throws expcap::Error on an
// empty or non-8-bit-BGR frame. A frame without skin gives face_present = false, never an error.
FaceMask SegmentFace(const cv::Mat& bgr, const SkinModel& model, const SegmentOptions& options = {},
                     const std::optional<cv::Rect>& previous_box_in_image = std::nullopt);

// Fraction (0..1) of the pixels inside `box_in_image` (clipped to the frame) that the model calls
// skin, sampled on a grid of at most ~48x48 points: a cheap test of whether a face is still where
// a tracker believes it is. 0 for a box outside the frame.
double SkinFractionInBox(const cv::Mat& bgr, const SkinModel& model, const cv::Rect& box_in_image);

// Raw per-pixel classification at full resolution (CV_8U, 255 = skin), no cleanup; for
// inspection, tests and learning checks.
cv::Mat ClassifySkin(const cv::Mat& bgr, const SkinModel& model);

}  // namespace expcap::capture
