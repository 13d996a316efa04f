#include "expcap/landmarks/scheme.h"

#include <cassert>

namespace expcap::landmarks {
namespace {

// Table of shared/docs/point-scheme.md; expcap index = iBUG index for 0..27, iBUG - 1 for 29..59.
constexpr std::array<PointInfo, kNumPoints> kPoints = {{
    {0, "jaw_0", Part::kJaw, 0},
    {1, "jaw_1", Part::kJaw, 1},
    {2, "jaw_2", Part::kJaw, 2},
    {3, "jaw_3", Part::kJaw, 3},
    {4, "jaw_4", Part::kJaw, 4},
    {5, "jaw_5", Part::kJaw, 5},
    {6, "jaw_6", Part::kJaw, 6},
    {7, "jaw_7", Part::kJaw, 7},
    {8, "chin", Part::kJaw, 8},
    {9, "jaw_9", Part::kJaw, 9},
    {10, "jaw_10", Part::kJaw, 10},
    {11, "jaw_11", Part::kJaw, 11},
    {12, "jaw_12", Part::kJaw, 12},
    {13, "jaw_13", Part::kJaw, 13},
    {14, "jaw_14", Part::kJaw, 14},
    {15, "jaw_15", Part::kJaw, 15},
    {16, "jaw_16", Part::kJaw, 16},
    {17, "brow_left_outer", Part::kBrowLeft, 17},
    {18, "brow_left_1", Part::kBrowLeft, 18},
    {19, "brow_left_2", Part::kBrowLeft, 19},
    {20, "brow_left_3", Part::kBrowLeft, 20},
    {21, "brow_left_inner", Part::kBrowLeft, 21},
    {22, "brow_right_inner", Part::kBrowRight, 22},
    {23, "brow_right_1", Part::kBrowRight, 23},
    {24, "brow_right_2", Part::kBrowRight, 24},
    {25, "brow_right_3", Part::kBrowRight, 25},
    {26, "brow_right_outer", Part::kBrowRight, 26},
    {27, "nose_bridge_top", Part::kNose, 27},
    {28, "nose_bridge_lower", Part::kNose, 29},
    {29, "nose_tip", Part::kNose, 30},
    {30, "nose_wing_left", Part::kNose, 31},
    {31, "nose_base_1", Part::kNose, 32},
    {32, "nose_bottom", Part::kNose, 33},
    {33, "nose_base_3", Part::kNose, 34},
    {34, "nose_wing_right", Part::kNose, 35},
    {35, "eye_left_outer_corner", Part::kEyeLeft, 36},
    {36, "eye_left_upper_1", Part::kEyeLeft, 37},
    {37, "eye_left_upper_2", Part::kEyeLeft, 38},
    {38, "eye_left_inner_corner", Part::kEyeLeft, 39},
    {39, "eye_left_lower_2", Part::kEyeLeft, 40},
    {40, "eye_left_lower_1", Part::kEyeLeft, 41},
    {41, "eye_right_inner_corner", Part::kEyeRight, 42},
    {42, "eye_right_upper_1", Part::kEyeRight, 43},
    {43, "eye_right_upper_2", Part::kEyeRight, 44},
    {44, "eye_right_outer_corner", Part::kEyeRight, 45},
    {45, "eye_right_lower_2", Part::kEyeRight, 46},
    {46, "eye_right_lower_1", Part::kEyeRight, 47},
    {47, "mouth_corner_left", Part::kMouth, 48},
    {48, "upper_lip_1", Part::kMouth, 49},
    {49, "upper_lip_2", Part::kMouth, 50},
    {50, "upper_lip_top", Part::kMouth, 51},
    {51, "upper_lip_4", Part::kMouth, 52},
    {52, "upper_lip_5", Part::kMouth, 53},
    {53, "mouth_corner_right", Part::kMouth, 54},
    {54, "lower_lip_5", Part::kMouth, 55},
    {55, "lower_lip_4", Part::kMouth, 56},
    {56, "lower_lip_bottom", Part::kMouth, 57},
    {57, "lower_lip_2", Part::kMouth, 58},
    {58, "lower_lip_1", Part::kMouth, 59},
}};

constexpr std::array<int, 17> kJaw = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
constexpr std::array<int, 5> kBrowLeft = {17, 18, 19, 20, 21};
constexpr std::array<int, 5> kBrowRight = {22, 23, 24, 25, 26};
constexpr std::array<int, 8> kNose = {27, 28, 29, 30, 31, 32, 33, 34};
constexpr std::array<int, 6> kEyeLeft = {35, 36, 37, 38, 39, 40};
constexpr std::array<int, 6> kEyeRight = {41, 42, 43, 44, 45, 46};
constexpr std::array<int, 12> kMouth = {47, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58};
constexpr std::array<int, 1> kNoseBottomGroup = {kNoseBottom};

constexpr std::array<std::string_view, kNumParts> kPartNames = {
    "jaw", "brow_left", "brow_right", "nose", "eye_left", "eye_right", "mouth"};

}  // namespace

std::span<const PointInfo> Points() { return kPoints; }

const PointInfo& Point(int index) {
  assert(index >= 0 && index < kNumPoints);
  return kPoints[static_cast<size_t>(index)];
}

std::string_view PartName(Part part) { return kPartNames[static_cast<size_t>(part)]; }

std::optional<Part> PartFromName(std::string_view name) {
  for (Part p : kAllParts) {
    if (PartName(p) == name) return p;
  }
  return std::nullopt;
}

std::span<const int> PartPoints(Part part) {
  switch (part) {
    case Part::kJaw: return kJaw;
    case Part::kBrowLeft: return kBrowLeft;
    case Part::kBrowRight: return kBrowRight;
    case Part::kNose: return kNose;
    case Part::kEyeLeft: return kEyeLeft;
    case Part::kEyeRight: return kEyeRight;
    case Part::kMouth: return kMouth;
  }
  return {};
}

bool PartIsClosed(Part part) {
  return part == Part::kEyeLeft || part == Part::kEyeRight || part == Part::kMouth;
}

std::optional<int> FromIbug68(int ibug_index) {
  if (ibug_index < 0 || ibug_index > 59 || ibug_index == 28) return std::nullopt;
  return ibug_index < 28 ? ibug_index : ibug_index - 1;
}

int ToIbug68(int expcap_index) { return Point(expcap_index).ibug68; }

std::span<const int> ArrangementGroup(ArrangementPoint which) {
  switch (which) {
    case ArrangementPoint::kBrowLeft: return kBrowLeft;
    case ArrangementPoint::kBrowRight: return kBrowRight;
    case ArrangementPoint::kEyeLeft: return kEyeLeft;
    case ArrangementPoint::kEyeRight: return kEyeRight;
    case ArrangementPoint::kNoseBottom: return kNoseBottomGroup;
    case ArrangementPoint::kMouth: return kMouth;
  }
  return {};
}

std::string_view ArrangementName(ArrangementPoint which) {
  constexpr std::array<std::string_view, kNumArrangementPoints> kNames = {
      "brow_left", "brow_right", "eye_left", "eye_right", "nose_bottom", "mouth"};
  return kNames[static_cast<size_t>(which)];
}

}  // namespace expcap::landmarks
