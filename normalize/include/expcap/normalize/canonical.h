// Normalisation of faces into one canonical frame shared by all people (paper 6.2 step 1: "each
// of outside corners of right and left eyes and the bottom point of nose are used to normalize
// input images ... by adjusting the area of triangle composed by these three points").
//
// The canonical frame, defined by the normalisation triangle T = (p35, p44, p32) of a face
// (landmarks::kOuterEyeCornerLeft, kOuterEyeCornerRight, kNoseBottom):
//  - origin: the centroid of T, (p35 + p44 + p32) / 3;
//  - x axis: the direction from p35 to p44 (image-left to image-right outer eye corner), so the
//    eyes are level;
//  - y axis: x turned by +90 degrees in image orientation, i.e. pointing down the face (towards
//    the nose bottom), as image y does; the map is a proper similarity (no reflection);
//  - unit: the scale for which T's area is kCanonicalTriangleArea canonical units squared.
// With the area 0.3, a typical face (nose bottom about 0.6 inter-ocular distances below the eye
// line) has an inter-ocular distance close to 1 canonical unit, so displacements read roughly as
// fractions of the inter-ocular distance (IOD).
//
// Methods (how each frame's canonical_from_image is found), trading robustness for fidelity:
//  - kTriangle (default, the paper's method): each frame's own triangle, exactly as defined above.
//    Exact and parameter-free; uses three points only, so tracking noise on them moves the whole
//    frame.
//  - kSimilarity: least-squares similarity (Umeyama) of the frame's stable points onto the
//    person's neutral shape in the canonical frame (which itself comes from the neutral's
//    triangle). Averages the noise of many points; assumes those points do not move in the
//    expression.
//  - kRobustSimilarity: the same fit with a Huber loss (Ceres), for noisy or partly wrong points.
//  - kAffine: the exact affine map of the frame's triangle onto the neutral's canonical triangle.
//    Also absorbs shear and anisotropic scale (a small yaw or pitch of the head), at the price of
//    forcing the three triangle points to never move and of amplifying their noise the most.
// Measured comparison: see normalize/README.md and tests/normalize/canonical_test.cc.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "expcap/landmarks/shape.h"

namespace expcap::normalize {

// Area of the normalisation triangle in the canonical frame, canonical units squared.
inline constexpr double kCanonicalTriangleArea = 0.3;

enum class Method { kTriangle, kSimilarity, kRobustSimilarity, kAffine };
// "triangle", "similarity", "robust-similarity", "affine".
std::string_view MethodName(Method method);
std::optional<Method> MethodFromName(std::string_view name);

// The points treated as rigid for the similarity fits: the four eye corners and the nose.
std::vector<int> DefaultStablePoints();

struct NormalizeOptions {
  Method method = Method::kTriangle;
  // Expcap indices used by kSimilarity / kRobustSimilarity (at least 2, distinct, in range).
  std::vector<int> stable_points = DefaultStablePoints();
  // Huber loss scale of kRobustSimilarity, in canonical units (residuals beyond it count
  // linearly): 0.02 is about 2% of the IOD, a few times the noise of a good tracker.
  double huber_scale = 0.02;
  int max_iterations = 50;  // Ceres iterations of kRobustSimilarity
  void Check() const;       // throws expcap::Error naming the bad field
};

// The triangle normalisation of one face: the similarity mapping its image coordinates into its
// canonical frame (defined above). Throws expcap::Error if a triangle point is not finite or the
// triangle is degenerate (area below 1e-9 of the squared IOD, or zero IOD) or reflected (nose
// bottom above the eye line).
landmarks::Affine2d TriangleCanonicalFromImage(const landmarks::Shape& shape_in_image);

// Least-squares similarity (rotation, uniform scale, translation; Umeyama 1991) mapping
// `from[i]` onto `to[i]` over `indices`. Throws expcap::Error when the points are not finite or
// all coincide.
landmarks::Affine2d FitSimilarity(const landmarks::Shape& from, const landmarks::Shape& to,
                                  std::span<const int> indices);
// The same with a Huber loss of scale `huber_scale` (units of `to`), solved by Ceres starting
// from the least-squares fit. Throws expcap::Error if Ceres reports a failure.
landmarks::Affine2d FitSimilarityRobust(const landmarks::Shape& from, const landmarks::Shape& to,
                                        std::span<const int> indices, double huber_scale,
                                        int max_iterations);
// The exact affine map sending from[i] to to[i] for the three indices. Throws expcap::Error if
// either triangle is degenerate.
landmarks::Affine2d FitAffineExact(const landmarks::Shape& from, const landmarks::Shape& to,
                                   const std::array<int, 3>& indices);

// Signed area of the normalisation triangle (p35, p44, p32) in the shape's own units; positive
// when the nose bottom is below the eye line in image orientation (y down).
double TriangleArea(const landmarks::Shape& shape);

// Normalises the frames of one person, given their neutral face. Immutable after construction.
class Normalizer {
 public:
  // Throws expcap::Error on bad options or a neutral face that cannot be normalised.
  Normalizer(const landmarks::Shape& neutral_in_image, const NormalizeOptions& options);

  const NormalizeOptions& options() const { return options_; }
  // The neutral face in the canonical frame (its own triangle normalisation, for every method).
  const landmarks::Shape& neutral_in_canonical() const { return neutral_in_canonical_; }
  const landmarks::Affine2d& neutral_canonical_from_image() const {
    return neutral_canonical_from_image_;
  }
  // canonical_from_image of a frame of this person, by the chosen method. Throws expcap::Error
  // if the points it needs are not finite or degenerate.
  landmarks::Affine2d CanonicalFromImage(const landmarks::Shape& shape_in_image) const;

 private:
  NormalizeOptions options_;
  landmarks::Affine2d neutral_canonical_from_image_;
  landmarks::Shape neutral_in_canonical_;
};

}  // namespace expcap::normalize
