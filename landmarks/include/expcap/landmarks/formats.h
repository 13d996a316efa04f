// Files that carry points. Every reader validates strictly and throws expcap::Error naming the
// file, the line and the field ("track.csv:12: field x_7: not a number 'abc'"); nothing is guessed.
// Every writer replaces its target atomically (base/atomic_file.h).
//
// Formats:
//  - JSON (expcap's own, versioned): {"format":"expcap-shapes","version":1,"scheme":"expcap59",
//    "metadata":{...},"frames":[{"frame":0,"timestamp":0.0,"success":true,"confidence":1.0,
//    "points":[[x,y],...59],"point_confidence":[...59],"stabilized_from_image":[[a,b,c],[d,e,f]]}]}
//    Points of an unsuccessful frame may be null (the whole list, a point or a coordinate).
//    Other format names, newer versions and other schemes are refused; metadata.coordinate_frame
//    is "image" or "canonical"; point_confidence and stabilized_from_image are optional.
//    Written with one frame a line.
//  - Track CSV (point-scheme.md): frame,timestamp,confidence,success,x_0..x_58,y_0..y_58
//    A success=0 row may have empty or NaN coordinates (NaN is written as an empty field).
//  - iBUG .pts: "version: 1", "n_points: 68" (mapped to 59) or 59, "{", one "x y" a line, "}".
// In every format: frame indices are unique and >= 0, timestamps finite, confidence in [0, 1], and
// a successful frame has 59 finite points. Numbers are written in the shortest form that reads
// back to the same double, so write-then-read is bit-exact.
#pragma once

#include <filesystem>
#include <vector>

#include <Eigen/Core>

#include "expcap/landmarks/shape.h"

namespace expcap::landmarks {

inline constexpr int kJsonFormatVersion = 1;

ShapeSequence ReadSequenceJson(const std::filesystem::path& path);
void WriteSequenceJson(const ShapeSequence& sequence, const std::filesystem::path& path);

ShapeSequence ReadTrackCsv(const std::filesystem::path& path);
void WriteTrackCsv(const ShapeSequence& sequence, const std::filesystem::path& path);

// Raw .pts: every point as written (68 or 59 of them, or another count for RawPts only).
std::vector<Eigen::Vector2d> ReadPtsRaw(const std::filesystem::path& path);
void WritePtsRaw(const std::vector<Eigen::Vector2d>& points, const std::filesystem::path& path);
// A .pts of 68 (mapped by the scheme) or 59 points as a Shape; any other count is refused.
Shape ReadPts(const std::filesystem::path& path);
void WritePts(const Shape& shape, const std::filesystem::path& path);  // 59 points

// 68 iBUG points -> 59 (drops iBUG 28 and the inner lips). Throws if size != 68.
Shape ShapeFromIbug68(const std::vector<Eigen::Vector2d>& ibug68);

// Reads any of the above by extension (.json, .csv, .pts); a .pts becomes a one-frame sequence
// with success=true. Throws Error for an unknown extension.
ShapeSequence ReadAnyPoints(const std::filesystem::path& path);
// Writes by extension (.json or .csv).
void WriteAnyPoints(const ShapeSequence& sequence, const std::filesystem::path& path);

// The first successful frame's shape of a points file (for --init FILE, retarget --face FILE);
// throws if there is none, or if any point is non-finite.
Shape ReadFirstShape(const std::filesystem::path& path);

}  // namespace expcap::landmarks
