// Block matching of one feature point (paper 6.1 step 3): a square block (template) taken around
// the point in one frame is searched for in a window of the next frame. Blocks and windows are
// sampled through an affine map ("patch frame" -> image), so the caller can match in the
// stabilised frame of 6.1 step 2 without warping whole images: only the pixels compared are
// resampled.
//
// Units: patch and window coordinates are pixels of the patch frame (for the tracker: stabilised
// first-frame pixels), origin at the patch's top-left sample, x right, y down.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "expcap/landmarks/shape.h"

namespace expcap::tracking {

// Matching cost. SAD and SSD compare grey levels directly; ZNCC (zero-mean normalised cross
// correlation, cost = 1 - ncc) ignores gain and offset, so it survives lighting drift.
enum class MatchCost { kSad, kSsd, kZncc };
// Search strategy over integer offsets: exhaustive, a large-then-small diamond descent from the
// predicted offset, or coarse-to-fine (full search at half resolution, then +-2 px at full).
enum class SearchStrategy { kFull, kDiamond, kPyramid };
// Sub-pixel refinement of the best integer offset: none, a separable parabola through the cost
// at the neighbouring offsets, or a least-squares patch alignment (Gauss-Newton on translation,
// gain and bias, bicubic interpolation of the window).
enum class Subpixel { kNone, kParabola, kLeastSquares };

std::string_view MatchCostName(MatchCost c);
std::string_view SearchStrategyName(SearchStrategy s);
std::string_view SubpixelName(Subpixel s);
std::optional<MatchCost> MatchCostFromName(std::string_view name);
std::optional<SearchStrategy> SearchStrategyFromName(std::string_view name);
std::optional<Subpixel> SubpixelFromName(std::string_view name);

struct BlockMatchOptions {
  int block = 11;   // block side in pixels (odd, >= 5): the template is block x block samples
  int search = 8;   // search range in pixels: offsets in [-search, search]^2 are considered
  MatchCost cost = MatchCost::kZncc;
  SearchStrategy strategy = SearchStrategy::kDiamond;
  Subpixel subpixel = Subpixel::kLeastSquares;
  void Check() const;  // throws expcap::Error naming the bad field
  int window() const { return block + 2 * search; }  // window side in pixels
};

// A square grey-level patch, row-major float samples (0..255). A template may carry a weight
// per sample (0 or 1; empty = all 1): samples of weight 0 take no part in the cost, so a block on
// the face contour compares only face pixels, not the background the face moves over.
struct Patch {
  int size = 0;
  std::vector<float> px;
  std::vector<float> weight;
  float at(int x, int y) const { return px[static_cast<size_t>(y * size + x)]; }
};

// Samples a size x size patch from an 8-bit single-channel image: sample (u, v) is the bilinear
// interpolation of `gray` at image_from_patch * (u, v, 1). Outside the image, the nearest border
// pixel is used. Returns the fraction of samples that fell outside the image (0..1).
double SamplePatch(const cv::Mat& gray, const landmarks::Affine2d& image_from_patch, int size,
                   Patch* out);

// A search window sampled on demand (issue 7: the diamond search and the refinement read about
// half of a window's samples). Each sample is computed the first time a match reads it, by the
// same arithmetic as SamplePatch (the same recurrence along a row), so a match on it is bit for
// bit the match on SamplePatch's window. A window not wholly inside the image is sampled at
// once, as SamplePatch does. The image must outlive the window's use (until the next Reset).
class LazyWindow {
 public:
  // As SamplePatch(gray, image_from_patch, size, &patch): returns the fraction of samples that
  // fall outside the image; samples nothing yet when the window is inside.
  double Reset(const cv::Mat& gray, const landmarks::Affine2d& image_from_patch, int size);
  // Samples columns [x0, x0 + w) of rows [y0, y0 + h) (clipped to the window) not sampled yet.
  void Need(int x0, int y0, int w, int h);
  void NeedAll() { Need(0, 0, patch_.size, patch_.size); }
  // The samples; those no Need() covered are unspecified.
  const Patch& patch() const { return patch_; }
  int sampled() const;  // samples computed since Reset (tests, benchmarks)

 private:
  struct Row {
    int lo = 0, hi = 0;      // columns [lo, hi) are sampled
    double x = 0, y = 0;     // the row's image position at column hi
  };
  Patch patch_;
  std::vector<Row> rows_;
  bool all_ = true;  // every sample is valid
  const uint8_t* base_ = nullptr;
  size_t step_ = 0;
  double a_ = 0, b_ = 0, c_ = 0, d_ = 0, e_ = 0, f_ = 0;  // image_from_patch
};

// image_from_patch for a size x size patch centred on point `center` of a frame F with map
// image_from_frame, at `step` frame pixels per sample (1 = full resolution, 2 = half).
landmarks::Affine2d PatchToImage(const landmarks::Affine2d& image_from_frame,
                                 const Eigen::Vector2d& center, int size, double step = 1.0);

struct MatchResult {
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();  // best offset from the window centre, px
  double cost = 0.0;   // cost at the best integer offset (per sample)
  double ncc = 0.0;    // normalised cross-correlation at the best integer offset, -1..1
  int evaluations = 0; // cost evaluations used (for benchmarks)
};

// Finds `templ` (block x block) in `window` (window() x window(), centred on the predicted
// position). `start` is the integer offset the descent strategies begin at (ignored by full
// search). For kPyramid, `window_half` must be the same window sampled at step 2 (size
// block + search, rounded to odd) and `templ_half` the template at step 2 (block/2 rounded to odd);
// pass nullptr for other strategies.
MatchResult MatchBlock(const Patch& templ, const Patch& window, const BlockMatchOptions& options,
                       Eigen::Vector2i start = Eigen::Vector2i::Zero(),
                       const Patch* templ_half = nullptr, const Patch* window_half = nullptr);

struct RefineTerms;

// MatchBlock on a lazily sampled window (the same result bit for bit; kPyramid samples it whole).
MatchResult MatchBlock(const Patch& templ, LazyWindow& window, const BlockMatchOptions& options,
                       Eigen::Vector2i start = Eigen::Vector2i::Zero(),
                       const Patch* templ_half = nullptr, const Patch* window_half = nullptr);

// Full search over the offsets within +-radius of `centre` (clipped to the window), then the
// options' sub-pixel refinement; the window may have any size >= the template's (difference
// even). Used to re-anchor a point to its first-frame template near another template's match.
MatchResult MatchBlockNear(const Patch& templ, const Patch& window, const BlockMatchOptions& options,
                           Eigen::Vector2i centre, int radius);
// `terms`: templ's RefineTerms when the caller keeps them (their statistics are used; the same
// result).
MatchResult MatchBlockNear(const Patch& templ, LazyWindow& window, const BlockMatchOptions& options,
                           Eigen::Vector2i centre, int radius, const RefineTerms* terms = nullptr);

// The template's terms of the least-squares refinement (Subpixel::kLeastSquares): its weighted
// gradient Jacobian per sample and their 4x4 normal matrix. They depend on the template alone, so
// a template that stays (the first-frame one) computes them once (issue 7).
// Also the template's statistics that every cost evaluation reuses (its weighted zero-mean
// samples, their norm and the weights' sum), which MatchBlockNear takes when given.
struct RefineTerms {
  int size = 0;  // template side they were computed for (0: none)
  std::vector<Eigen::Vector4f> jac;
  Eigen::Matrix4f normal = Eigen::Matrix4f::Zero();
  std::vector<float> zero_mean;  // (t - mean) * weight
  double norm = 0.0;   // of zero_mean
  double count = 0.0;  // sum of weights
  void Compute(const Patch& templ);
};

// Sub-pixel position (options.subpixel) of the integer offset `best` of `templ` in `window`, as
// an offset from the window centre; lets a caller search with kNone and refine only the winner.
// `terms`: templ's RefineTerms when the caller keeps them (else computed here; the same result).
Eigen::Vector2d RefineOffset(const Patch& templ, const Patch& window, const BlockMatchOptions& options,
                             Eigen::Vector2i best, const RefineTerms* terms = nullptr);
Eigen::Vector2d RefineOffset(const Patch& templ, LazyWindow& window, const BlockMatchOptions& options,
                             Eigen::Vector2i best, const RefineTerms* terms = nullptr);

// Sizes of the half-resolution template and window used by kPyramid.
int HalfBlock(const BlockMatchOptions& options);
int HalfWindow(const BlockMatchOptions& options);

// Normalised cross-correlation of two equally sized patches (-1..1; 0 if either is flat).
double Ncc(const Patch& a, const Patch& b);

}  // namespace expcap::tracking
