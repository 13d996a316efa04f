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

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "expcap/landmarks/shape.h"

namespace expcap {
class AtomicFileWriter;
}  // namespace expcap

namespace expcap::landmarks {

inline constexpr int kJsonFormatVersion = 1;

// Frame indices seen so far by a streaming writer, as merged runs [first, last], so that checking
// for a duplicate costs O(1) memory for the usual increasing track, not one entry per frame.
class FrameIndexSet {
 public:
  bool Contains(int64_t index) const;
  // False (and no change) if `index` was already inserted.
  bool Insert(int64_t index);

 private:
  std::map<int64_t, int64_t> runs_;  // first -> last, disjoint and not adjacent
};

// Streaming writers: the header goes out at construction, one frame per Append() (validated as
// the whole-sequence writers do, so nothing the readers would refuse is written), and Commit()
// renames the finished file onto the target. Until Commit() succeeds the target is untouched: a
// writer destroyed without it (an error midway) removes its temporary file. Output is byte for
// byte that of WriteSequenceJson / WriteTrackCsv for the same frames, which use these writers.
// Memory does not grow with the number of frames (for increasing frame indices).
class SequenceJsonWriter {
 public:
  // Throws Error for metadata WriteSequenceJson refuses (scheme, coordinate frame, settings that
  // are not JSON) or a target folder that is missing or not writable.
  SequenceJsonWriter(const std::filesystem::path& path, const SequenceMetadata& meta);
  ~SequenceJsonWriter();
  SequenceJsonWriter(const SequenceJsonWriter&) = delete;
  SequenceJsonWriter& operator=(const SequenceJsonWriter&) = delete;

  // Throws Error naming the frame for a record WriteSequenceJson refuses (nothing is written).
  void Append(const FrameRecord& frame);
  // Closes the frame list and replaces the target. Throws Error on I/O failure. Once only.
  void Commit();
  int64_t frames_written() const { return frames_written_; }

 private:
  std::filesystem::path path_;
  std::unique_ptr<AtomicFileWriter> out_;
  FrameIndexSet seen_;
  int64_t frames_written_ = 0;
};

// Track CSV (point-scheme.md), streaming; see SequenceJsonWriter.
class TrackCsvWriter {
 public:
  explicit TrackCsvWriter(const std::filesystem::path& path);
  ~TrackCsvWriter();
  TrackCsvWriter(const TrackCsvWriter&) = delete;
  TrackCsvWriter& operator=(const TrackCsvWriter&) = delete;

  void Append(const FrameRecord& frame);
  void Commit();
  int64_t frames_written() const { return frames_written_; }

 private:
  std::filesystem::path path_;
  std::unique_ptr<AtomicFileWriter> out_;
  FrameIndexSet seen_;
  int64_t frames_written_ = 0;
};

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
