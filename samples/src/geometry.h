// Private helpers shared by the samples sources: point roles by name (scheme.h is the only place
// that knows indices), deterministic random numbers, and smooth curves through points.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "expcap/landmarks/scheme.h"
#include "expcap/landmarks/shape.h"

namespace expcap::samples::internal {

// Whether the scheme's name of point i contains `word` ("upper", "lower", "inner", "wing", ...).
bool NameHas(int i, std::string_view word);
bool InPart(int i, landmarks::Part part);

// Mixes seeds and stream ids into one 64-bit seed (splitmix64), so each use of randomness
// (person geometry, appearance, background, frame noise) has its own stream.
uint64_t MixSeed(uint64_t a, uint64_t b);

// Catmull-Rom curve through `pts` (closed: back to the first), `per_segment` samples a segment.
std::vector<cv::Point2d> CatmullRom(const std::vector<cv::Point2d>& pts, int per_segment,
                                    bool closed);

inline cv::Point2d ToCv(const Eigen::Vector2d& p) { return {p.x(), p.y()}; }

// The mouth's inner-lip outline, derived from the outer lip points (the 59-point scheme tracks
// only the outer contour). Indices of the outer upper/lower points whose inner counterparts are
// used, paired by x (upper[j] faces lower[j]), ordered left to right in the face frame.
struct InnerLipLayout {
  std::vector<int> upper;  // outer upper-lip points near the centre
  std::vector<int> lower;  // outer lower-lip points facing them
};
InnerLipLayout MakeInnerLipLayout(const landmarks::Shape& neutral_in_face);
// Inner lip points for `shape` (same frame as `neutral`): each keeps its neutral offset from its
// outer point (the lip's thickness); where upper and lower would cross, both meet halfway
// (lips pressed together). Returns upper inner points then lower inner points.
std::vector<Eigen::Vector2d> InnerLipPoints(const InnerLipLayout& layout,
                                            const landmarks::Shape& neutral,
                                            const landmarks::Shape& shape);

}  // namespace expcap::samples::internal
