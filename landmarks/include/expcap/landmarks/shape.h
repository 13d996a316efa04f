// Value types for point sets: one face's 59 points (Shape) and a tracked sequence of them.
// A Shape carries no frame of its own: its owner says which one it is in (image pixels for a
// track, the canonical frame for normalised motion); names such as `shape_in_image` say so.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "expcap/landmarks/scheme.h"

namespace expcap::landmarks {

struct Shape {
  std::array<Eigen::Vector2d, kNumPoints> points;

  Shape();  // All points NaN (no data).
  static Shape Zero();

  Eigen::Vector2d& operator[](int i) { return points[static_cast<size_t>(i)]; }
  const Eigen::Vector2d& operator[](int i) const { return points[static_cast<size_t>(i)]; }

  bool AllFinite() const;
  // |p35 - p44| in the shape's own units.
  double InterOcularDistance() const;
  Eigen::Vector2d Centroid() const;
  Eigen::Vector2d MeanOf(std::span<const int> indices) const;
  std::array<Eigen::Vector2d, kNumArrangementPoints> ArrangementPoints() const;

  // As a 2x59 matrix (column i = point i) and back.
  Eigen::Matrix<double, 2, kNumPoints> AsMatrix() const;
  static Shape FromMatrix(const Eigen::Matrix<double, 2, kNumPoints>& m);

  Shape operator+(const Shape& other) const;
  Shape operator-(const Shape& other) const;
  Shape operator*(double s) const;
};

// Mean point-to-point distance between two shapes divided by `reference`'s inter-ocular distance
// (the usual NME). Both must be finite.
double NormalizedMeanError(const Shape& shape, const Shape& reference);

// 2x3 affine map of points: y = A * [x; 1].
using Affine2d = Eigen::Matrix<double, 2, 3>;
Eigen::Vector2d Apply(const Affine2d& t, const Eigen::Vector2d& x);
Shape Apply(const Affine2d& t, const Shape& s);
Affine2d Inverse(const Affine2d& t);
Affine2d Compose(const Affine2d& outer, const Affine2d& inner);  // outer after inner
Affine2d IdentityAffine();

struct FrameRecord {
  int64_t frame_index = 0;   // 0-based index of the frame in its source
  double timestamp_s = 0.0;  // seconds, from the stream's own timestamps
  bool success = false;      // false: face lost or not tracked; points may be NaN
  double confidence = 0.0;   // overall confidence in [0, 1]
  Shape shape;               // 59 points in the sequence's coordinate frame
  // Per-point confidence in [0, 1]; empty when the source carries none (CSV, .pts).
  std::vector<double> point_confidence;
  // Tracking only: the stabilising transform (paper 6.1 step 2) mapping this frame's image
  // coordinates into the first frame's, when the tracker computed one.
  std::optional<Affine2d> stabilized_from_image;
};

struct SequenceMetadata {
  std::string source;             // video or file the points came from ("" if none)
  std::string source_sha256;      // content hash of the source when known
  double fps = 0.0;               // frames per second of the source, 0 if unknown
  int width = 0, height = 0;      // source frame size in pixels, 0 if unknown
  std::string scheme = std::string(kSchemeName);
  std::string coordinate_frame = "image";  // "image" (pixels, origin top-left) or "canonical"
  std::string generator;          // program and version that wrote it, e.g. "expcap 0.1.0 track"
  std::string settings_json;      // free-form JSON text of the settings that produced it
};

struct ShapeSequence {
  SequenceMetadata meta;
  std::vector<FrameRecord> frames;
};

}  // namespace expcap::landmarks
