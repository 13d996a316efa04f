// The 59-point scheme of expcap (shared/docs/point-scheme.md): iBUG-68 points 0..59 without the
// second nose-bridge point (iBUG 28). "Left"/"right" are as seen in the image. This header is the
// only place in expcap that knows point indices; everything else asks it.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string_view>

namespace expcap::landmarks {

inline constexpr int kNumPoints = 59;
inline constexpr int kNumIbugPoints = 68;
inline constexpr std::string_view kSchemeName = "expcap59";

enum class Part { kJaw, kBrowLeft, kBrowRight, kNose, kEyeLeft, kEyeRight, kMouth };
inline constexpr int kNumParts = 7;
inline constexpr std::array<Part, kNumParts> kAllParts = {
    Part::kJaw, Part::kBrowLeft, Part::kBrowRight, Part::kNose,
    Part::kEyeLeft, Part::kEyeRight, Part::kMouth};

struct PointInfo {
  int index;             // expcap index, 0..58
  std::string_view name; // e.g. "eye_left_inner_corner"
  Part part;
  int ibug68;            // index in the iBUG-68 layout
};

// All 59 points in index order.
std::span<const PointInfo> Points();
const PointInfo& Point(int index);

std::string_view PartName(Part part);           // "jaw", "brow_left", ...
std::optional<Part> PartFromName(std::string_view name);
// Indices of a part's points, in contour order.
std::span<const int> PartPoints(Part part);
// Whether a part's contour is closed (eyes, mouth) when drawn.
bool PartIsClosed(Part part);

// iBUG-68 index -> expcap index, or nullopt for points expcap does not track (28, 60..67).
std::optional<int> FromIbug68(int ibug_index);
int ToIbug68(int expcap_index);

// Points with a role in the method (point-scheme.md, "Points with a role in the method").
// Stabilisation reference, paper 6.1 step 2: the inner eye corners.
inline constexpr int kInnerEyeCornerLeft = 38;
inline constexpr int kInnerEyeCornerRight = 41;
// Normalisation triangle, paper 6.2 step 1: outer eye corners and the bottom of the nose.
inline constexpr int kOuterEyeCornerLeft = 35;
inline constexpr int kOuterEyeCornerRight = 44;
inline constexpr int kNoseBottom = 32;
// Inter-ocular distance for normalised errors (NME): |p35 - p44|.
inline constexpr int kInterOcularA = kOuterEyeCornerLeft;
inline constexpr int kInterOcularB = kOuterEyeCornerRight;
inline constexpr int kMouthCornerLeft = 47;
inline constexpr int kMouthCornerRight = 53;
inline constexpr int kUpperLipTop = 50;
inline constexpr int kLowerLipBottom = 56;
inline constexpr int kChin = 8;

// The six arrangement points of paper 3.2, each the mean of a point group:
// centre of each eyebrow, centre of each eye, bottom of the nose, centre of the mouth.
enum class ArrangementPoint { kBrowLeft, kBrowRight, kEyeLeft, kEyeRight, kNoseBottom, kMouth };
inline constexpr int kNumArrangementPoints = 6;
std::span<const int> ArrangementGroup(ArrangementPoint which);
std::string_view ArrangementName(ArrangementPoint which);

}  // namespace expcap::landmarks
