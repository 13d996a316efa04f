// Merge and collapse (paper 3.3, 5.1): the constraints a face drawing must meet after its part
// shapes and arrangement were exaggerated independently, the check that names every violation,
// and the smallest adjustment that removes them (a constrained least-squares problem, Ceres).
//
// Works on ANY 59-point shape -- a caricature, an animation frame, a speech frame, a tracked frame
// -- in any similarity frame (image pixels or canonical, y up or y down, mirrored or not): every
// constraint is stated in the shape's own *face frame*, computed from the shape itself:
//  - origin: the midpoint of the two eye centres (mean of points 35-40 and of 41-46);
//  - x axis: from the image-left eye centre to the image-right one;
//  - y axis: perpendicular to x, pointing towards the chin side (mean of chin, mouth centre and
//    nose bottom), so "below" means towards the chin whatever the input's orientation;
//  - unit: the inter-ocular distance (IOD, |p35 - p44|, point-scheme.md). All margins below are
//    fractions of the IOD, so they scale with the face.
// Face-frame x and y of a point are written x and y below.
//
// The constraints (ConstraintKind; each violation names its points and by how much, in IOD):
//  - kNonFinite: a point is NaN or infinite, or the IOD is zero (nothing else is checked then).
//  - kMouthIntoNose (5.1 a, "the mouth between the nose and the chin"): the upper-lip chain
//    (47..53) lies below the nose's polyline (27..34) by mouth_nose_margin where their x ranges
//    overlap ("chain A below chain B": each vertex of A below B's lowest segment at that x, and
//    each vertex of B above A's), and every mouth point lies below the nose bottom (32).
//  - kMouthIntoChin (5.1 a): the lower-lip chain (53..58, 47) lies above the lower jaw (3..13) by
//    mouth_chin_margin where their x ranges overlap.
//  - kLipsOverJaw (5.1 b, "lips never over the jaw"): every mouth point is inside the face
//    outline (see kOutsideFace) and at least jaw_margin from the jaw contour.
//  - kBrowIntoEye: each brow chain lies above its eye's upper-lid chain (35..38 / 41..44) by
//    brow_eye_margin where their x ranges overlap.
//  - kEyesOverlap: every point of the image-left eye lies left of every point of the image-right
//    eye by eye_gap.
//  - kEyeIntoNose: the centre of the image-left eye lies left of the nose bridge points (27, 28)
//    by eye_nose_margin, that of the image-right eye right of them. (The centre, not every point:
//    in a turned face the far eye's inner corner lies behind the bridge, which is no fault; a
//    contour that actually runs into the nose is a kPartsCross.)
//  - kOutsideFace ("the jaw enclosing the parts"): every eye and nose point is inside the face
//    outline and at least outline_margin from it. The outline is the jaw contour 0..16 closed
//    above by vertical sides from points 0 and 16 up to a line 1 IOD above the highest point.
//    The brows are not held inside it: in turned faces their outer ends pass the jaw's ends
//    (points 0, 16) in a quarter of the annotated faces; a brow crossing the jaw is kPartsCross.
//  - kSelfCrossing: a part's contour crosses itself (eyes and mouth closed, brows, jaw, nose open;
//    landmarks/shape_checks.h, exact segment tests).
//  - kPartsCross: the contours of two parts cross.
//  - kLipsSwapped: the upper lip (47..53) is not above the lower lip by lip_margin ("chain A
//    above chain B", the corners skipped). The mouth is then turned inside out: a thin lip
//    exaggerated past zero thickness is drawn with its lips swapped, a simple polygon of the wrong
//    orientation that no crossing test sees. (The eyes' lids are not held apart: closed and
//    squinting eyes bring them together, which kSelfCrossing judges.)
// Measured on the 811 annotated LFPW training shapes: see caricature/README.md ("Constraints").
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "expcap/landmarks/scheme.h"
#include "expcap/landmarks/shape.h"

namespace expcap::caricature {

enum class ConstraintKind {
  kNonFinite,
  kMouthIntoNose,
  kMouthIntoChin,
  kLipsOverJaw,
  kBrowIntoEye,
  kEyesOverlap,
  kEyeIntoNose,
  kOutsideFace,
  kSelfCrossing,
  kPartsCross,
  kLipsSwapped,
};
inline constexpr int kNumConstraintKinds = 11;
// "non_finite", "mouth_into_nose", "mouth_into_chin", "lips_over_jaw", "brow_into_eye",
// "eyes_overlap", "eye_into_nose", "outside_face", "self_crossing", "parts_cross",
// "lips_swapped".
std::string_view ConstraintName(ConstraintKind kind);

// Margins, in IOD (fractions of the shape's own inter-ocular distance). Defaults: a little under
// what the annotated faces keep (caricature/README.md has the measured distributions), so sound
// faces pass and a drawing keeps a visible gap between parts.
struct ConstraintOptions {
  double mouth_nose_margin = 0.015;
  double mouth_chin_margin = 0.04;
  double jaw_margin = 0.02;
  double brow_eye_margin = 0.03;
  double eye_gap = 0.15;
  double eye_nose_margin = 0.0;
  double outline_margin = 0.0;
  // 0: closed lips may touch but not swap.
  double lip_margin = 0.0;
  void Check() const;  // throws expcap::Error unless every margin is finite and in [0, 1]
};

// One violated constraint: its kind, the parts and points involved (expcap indices, sorted), and
// how far the worst of them misses it, in IOD (> 0; >= 0 for a crossing, 0 being a touch). Violations of one kind between the same
// parts are grouped into one.
struct Violation {
  ConstraintKind kind = ConstraintKind::kNonFinite;
  landmarks::Part part_a = landmarks::Part::kJaw;  // the part that is moved into / crosses
  landmarks::Part part_b = landmarks::Part::kJaw;  // the other part (== part_a when only one)
  std::vector<int> points;
  // For the margin constraints: margin minus the actual gap. For crossings: the depth of the
  // deepest crossing (the smallest distance an end point of one crossing segment has to move to
  // clear the other segment). For kNonFinite: infinity.
  double amount_iod = 0.0;
};
// One line, e.g. "brow_into_eye: brow_left into eye_left, points 19 20 37, by 0.031 IOD".
std::string Describe(const Violation& v);

// The face frame described above: x_in_face = face_from_shape * (x - origin). Throws
// expcap::Error for a shape whose eye points are not finite or whose IOD is zero.
struct FaceFrame {
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  Eigen::Matrix2d face_from_shape = Eigen::Matrix2d::Identity();  // rotation (+ reflection) / IOD
  static FaceFrame Of(const landmarks::Shape& shape);
  Eigen::Vector2d ToFace(const Eigen::Vector2d& x) const;
  Eigen::Vector2d FromFace(const Eigen::Vector2d& x_in_face) const;
};

// Every violated constraint of `shape` (empty: the shape may be drawn as it is). Microseconds.
std::vector<Violation> CheckConstraints(const landmarks::Shape& shape,
                                        const ConstraintOptions& options = {});

// The smallest gap per kind (index = static_cast<int>(ConstraintKind)), in IOD, ignoring the
// margins: how close the shape is to breaking each constraint (negative: already through). For
// the crossing kinds minus the deepest crossing's depth (0 when none: they have no gap to
// measure); for kNonFinite -inf when a point is not finite, else 0. The constraint of a kind with
// margin m holds when the gap is >= m. Used to choose the default margins (caricature/README.md).
std::array<double, kNumConstraintKinds> SmallestGaps(const landmarks::Shape& shape);

struct AdjustOptions {
  ConstraintOptions constraints;
  // Cost of the adjustment, in the face frame (IOD units): sum over points of |displacement|^2
  // plus edge_weight^2 times the sum over each part's contour edges of |change of the edge|^2.
  // A large edge_weight makes moving a part as a whole cheaper than bending it, so parts keep
  // their (exaggerated) shapes and slide apart rather than being squashed.
  double edge_weight = 2.0;
  // The solver aims at every margin plus this much (IOD), so the result passes the nominal check
  // with room for rounding after mapping back into the input's frame.
  double target_slack = 0.003;  // doubled each further round
  // Penalty continuation: the weight of a violated inequality starts here and grows by
  // penalty_growth per round until the check passes or max_rounds is reached.
  double initial_penalty = 1e3;
  double penalty_growth = 10.0;
  int max_rounds = 5;
  int max_iterations = 100;  // Ceres iterations per round
  void Check() const;        // throws expcap::Error naming the bad field
};

struct AdjustResult {
  landmarks::Shape shape;             // the adjusted shape, in the input's frame
  std::vector<Violation> before;      // violations of the input
  std::vector<Violation> after;       // violations left (empty unless the adjustment failed)
  double max_displacement_iod = 0.0;  // largest point displacement / the input's IOD
  int moved_points = 0;               // points displaced by more than 1e-6 IOD
  int rounds = 0;                     // penalty rounds used (0: nothing was violated)
  bool ok() const { return after.empty(); }
};

// The smallest adjustment (see AdjustOptions) of `shape` that meets every constraint of
// options.constraints. A shape without violations comes back bit for bit unchanged (rounds 0),
// without building a problem. Non-finite points cannot be adjusted: the result then has the input
// shape and `after` == `before`. Otherwise `after` is the check of the returned shape, so a
// caller that needs a sound shape tests ok() (AdjustOrThrow does). Milliseconds at most.
AdjustResult Adjust(const landmarks::Shape& shape, const AdjustOptions& options = {});
// Adjust, throwing expcap::Error that lists the violations left when it fails.
AdjustResult AdjustOrThrow(const landmarks::Shape& shape, const AdjustOptions& options = {});

// {"kind":..., "parts":[a,b], "points":[...], "amount_iod":...}
nlohmann::json ToJson(const Violation& v);
// {"ok":..., "before":[...], "after":[...], "max_displacement_iod":..., "moved_points":...,
//  "rounds":...} -- what `expcap caricature --json` lists as adjusted.
nlohmann::json ToJson(const AdjustResult& r);

}  // namespace expcap::caricature
