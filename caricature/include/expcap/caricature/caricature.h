// A caricature of a face through eigenspaces (paper 3, Fig. 1 and 2): every part's shape and the
// part arrangement are exaggerated independently in their eigenspaces (eigenspace.h), the
// exaggerated shapes are merged at the exaggerated arrangement, and the merge is made sound by
// the smallest adjustment that meets the drawing constraints (constraints.h, paper 3.3 and 5.1).
//
// Exaggeration of one space (paper 3.1 steps 2-3): the face's vector x (a part's points relative
// to its centre, or the six arrangement points), in the canonical frame, has the deviation
// d = x - mean; eq. 1 gives r_j = d . u_j; the residual e = d - sum_j r_j u_j (what the m
// components do not represent) is kept, and
//     P = mean + sum_j k_j r_j u_j + e                     (eq. 2 plus the residual)
// so that with every k_j = 1 the face is reproduced exactly. The magnification factor of a
// component follows its "ratio of score" s_j:
//     k_j = 1 + (K - 1) * w(s_j),  w = 0 below the threshold, rising linearly to 1 at `full`,
// where K is the intensity the user asks for (1: the face itself; 2: twice as far from the mean in
// the components that distinguish the face). Components below the threshold keep k_j = 1 (they
// are left as they are); `zero_below_threshold` instead sets them to 0, the paper's literal
// reading, which pulls the face towards the mean there (an anti-caricature in those components).
// Two readings of the ratio of score (the paper does not define it), an option:
//  - kSigma (default): s_j = |r_j| / sigma_j, the coefficient in standard deviations of the
//    training population (Mo, Lewis and Neumann 2004, "Improved automatic caricature by feature
//    normalization and exaggeration": a feature is distinctive by how unusual it is, not by how
//    large; they exaggerate what lies beyond about 2 sigma).
//  - kShare: s_j = r_j^2 / |d|^2, the component's share of the face's squared deviation in that
//    space (the contribution ratio of PCA applied to one face).
// The README (section "Caricatures") argues the choice.
//
// Merge (paper 3.3): each exaggerated part shape is placed at its anchor (face_model.h) in the
// exaggerated arrangement; the jaw, which has no arrangement point, is moved by the
// least-squares affine map taking the input's six arrangement points onto the exaggerated ones
// (a face whose parts spread further down gets a longer face). Then constraints.h's Adjust.
// Shape-only (arrangement K = 1) therefore leaves the six arrangement points where they are, and
// arrangement-only (shape K = 1) only translates the parts, before the adjustment.
#pragma once

#include <map>
#include <string_view>
#include <optional>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "expcap/caricature/constraints.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/landmarks/scheme.h"
#include "expcap/landmarks/shape.h"

namespace expcap::caricature {

enum class ScoreRule { kSigma, kShare };
std::string_view ScoreRuleName(ScoreRule rule);  // "sigma", "share"
std::optional<ScoreRule> ScoreRuleFromName(std::string_view name);

struct CaricatureOptions {
  // Intensities K (1 = the face itself, 0 = the mean, > 1 caricature). Defaults: clearly a
  // caricature and still a sound drawing on the 811 LFPW faces (README, "Caricatures").
  double shape = 2.5;
  double arrangement = 2.0;
  // Per-part shape intensity overriding `shape` (e.g. mouth = 3).
  std::map<landmarks::Part, double> part_shape;
  ScoreRule rule = ScoreRule::kSigma;
  // kSigma: threshold and full in population standard deviations. Below 0.5 sigma a component
  // is ordinary (k = 1); it gets the whole intensity from 1.5 sigma on, so the features about
  // 7 in 10 faces do not have (beyond 1 sigma) are the ones drawn larger.
  double sigma_threshold = 0.5;
  double sigma_full = 1.5;
  // kShare: threshold and full as shares of the face's squared deviation in the space.
  double share_threshold = 0.02;
  double share_full = 0.2;
  bool zero_below_threshold = false;
  // Run the constraint adjustment after the merge (off only to study the raw merge).
  bool adjust = true;
  AdjustOptions adjust_options;
  void Check() const;  // throws expcap::Error naming the bad field
  double ShapeIntensity(landmarks::Part part) const;
};

// Magnification factors k_j of one space for coefficients r (eq. 1) given the space's standard
// deviations and the whole deviation's squared norm (for kShare), at intensity K.
Eigen::VectorXd MagnificationFactors(const Eigen::VectorXd& r, const Eigen::VectorXd& sigma,
                                     double deviation_squared_norm, double intensity,
                                     const CaricatureOptions& options);

// Eq. 2 with the residual for one space: mean + U (k .* r) + e, for x in that space's vector form.
Eigen::VectorXd ExaggerateVector(const landmarks::Pca& space, const Eigen::VectorXd& x,
                                 double intensity, const CaricatureOptions& options,
                                 Eigen::VectorXd* factors = nullptr);

struct Caricature {
  landmarks::Shape input_in_canonical;
  landmarks::Shape merged_in_canonical;   // exaggerated and merged, before the adjustment
  landmarks::Shape in_canonical;          // the caricature (adjusted)
  landmarks::Shape in_image;              // the caricature in the input's image pixels
  landmarks::Affine2d canonical_from_image = landmarks::IdentityAffine();  // of the input
  // Per part (width, height) of the caricature over the input's, measured along the canonical
  // axes (x: eye line, y: down the face), for scaling motion onto the caricature (paper 6.3).
  std::map<landmarks::Part, Eigen::Vector2d> size_ratio;
  // Magnification factors used per space (for reports).
  std::map<landmarks::Part, Eigen::VectorXd> part_factors;
  Eigen::VectorXd arrangement_factors;
  AdjustResult adjustment;                // what the merge adjustment changed
  // 1 when drawn at the intensities asked for; < 1 when the exaggeration had to be backed off
  // towards the input (intensities 1 + t (K - 1)) because the adjustment could not make it sound.
  double intensity_scale = 1.0;
};

// The caricature of one face given in image pixels. If the merge adjustment cannot make the
// exaggerated face sound, the exaggeration is backed off (intensity_scale). Throws expcap::Error when the face cannot
// be normalised (non-finite points, degenerate eye-nose triangle) or the options are invalid.
Caricature MakeCaricature(const landmarks::Shape& face_in_image, const Eigenspace& space,
                          const CaricatureOptions& options = {});

// The merge placement of paper 3.3 on its own: part shapes (each relative to its centre, scheme
// order) placed at their anchors in `arrangement` (2x6); the jaw moved by the least-squares affine
// map from `reference`'s arrangement to `arrangement`, applied to `reference`'s jaw centre. Parts
// missing from `part_shapes` keep `reference`'s shape. Canonical frame in and out.
landmarks::Shape MergeParts(const std::map<landmarks::Part, Eigen::Matrix2Xd>& part_shapes,
                            const Eigen::Matrix2Xd& arrangement, const landmarks::Shape& reference);

// The eigenspace's mean face with one space moved along one of its components by `sigmas`
// standard deviations (part = nullopt: the arrangement space), for pictures of the components.
landmarks::Shape ComponentFace(const Eigenspace& space, std::optional<landmarks::Part> part,
                               int component, double sigmas);

// {"size_ratio": {...}, "adjustment": ToJson(AdjustResult), "factors": {...}} for --json.
nlohmann::json CaricatureReport(const Caricature& c);

// The classic baseline (Brennan 1985; paper [1]): the whole face, similarity-aligned (all 59
// points, least squares) to the eigenspace's mean face, every point moved away from the mean by
// the factor `intensity`, mapped back to image pixels.
landmarks::Shape UniformExaggeration(const landmarks::Shape& face_in_image, const Eigenspace& space,
                                     double intensity);

}  // namespace expcap::caricature
