// Inputs for the library tests: deterministic entries (every value derived from a seed, so a
// test can recompute what must be stored) and synthetic tracks with known ground truth from
// expcap::samples.
#pragma once

#include <cmath>
#include <string>

#include "expcap/landmarks/shape.h"
#include "expcap/library/library.h"
#include "expcap/samples/synthetic.h"

namespace expcap::library::testing {

// An entry whose every value follows from `seed`; `frames` frames. Strings hold CSV-hostile
// characters (commas, quotes, a newline) so the exchange formats are exercised.
inline Entry DeterministicEntry(int seed, int frames) {
  Entry e;
  e.expression = "expr" + std::to_string(seed % 3);
  e.person = "person," + std::to_string(seed % 5);
  e.fps = 25.0 + 0.1 * seed;
  e.apex_index = frames / 2;
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    e.neutral_in_canonical[i] = Eigen::Vector2d(std::sin(seed + 0.37 * i), std::cos(seed * 1.3 + i) / 3.0);
  }
  for (int k = 0; k < frames; ++k) {
    e.frame_indices.push_back(100 + k);
    e.timestamps_s.push_back((100 + k) / e.fps);
    landmarks::Shape d;
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      d[i] = Eigen::Vector2d(1e-3 * std::sin(0.1 * k + seed + i), -1e-3 * std::cos(0.07 * k * i + seed));
    }
    e.displacement.push_back(d);
  }
  EntryProvenance& p = e.provenance;
  p.video = "/videos/clip " + std::to_string(seed) + ", \"take 2\".mp4";
  p.video_sha256 = std::string(64, static_cast<char>('a' + seed % 6));
  p.video_fps = 29.97;
  p.video_width = 640;
  p.video_height = 480;
  p.track = "/tracks/t" + std::to_string(seed) + ".csv";
  p.track_sha256 = std::string(64, static_cast<char>('0' + seed % 10));
  p.tracker = "expcap 0.1.0 track";
  p.tracker_settings = "{\"block\": 15,\n \"search\": \"a,b\"}";
  p.input = p.track;
  p.input_sha256 = p.track_sha256;
  p.input_kind = "track";
  p.first_frame = 100;
  p.apex_frame = 100 + frames / 2;
  p.last_frame = 100 + frames - 1;
  p.neutral_frame = 100;
  p.normalization = "triangle";
  p.normalization_json = "{\"method\":\"triangle\"}";
  p.neutral_rule = "first";
  return e;
}

// The face frame of a sample person put into an image: rotation `deg`, scale `s`, offset.
inline landmarks::Affine2d ImageFromFace(double deg, double s, double tx, double ty) {
  const double r = deg * M_PI / 180.0;
  landmarks::Affine2d t;
  t << s * std::cos(r), -s * std::sin(r), tx, s * std::sin(r), s * std::cos(r), ty;
  return t;
}

// A person's true face at `intensity` of `e`, image pixels.
inline landmarks::Shape TrueShapeInImage(const samples::Person& p, samples::Expression e,
                                         double intensity, const landmarks::Affine2d& image_from_face) {
  return landmarks::Apply(image_from_face,
                          p.neutral_in_face + samples::PersonExpressionDisplacement(p, e, intensity));
}

// A track of `frames` frames rising from neutral (frame 0) to the apex (last frame).
inline landmarks::ShapeSequence SyntheticTrack(const samples::Person& p, samples::Expression e,
                                               int frames, const landmarks::Affine2d& image_from_face,
                                               double fps = 25.0) {
  landmarks::ShapeSequence seq;
  seq.meta.fps = fps;
  seq.meta.width = 640;
  seq.meta.height = 480;
  seq.meta.source = "synthetic-person-" + std::to_string(p.id) + ".mp4";
  seq.meta.generator = "library test";
  seq.meta.settings_json = "{}";
  for (int k = 0; k < frames; ++k) {
    landmarks::FrameRecord f;
    f.frame_index = k;
    f.timestamp_s = k / fps;
    f.success = true;
    f.confidence = 1.0;
    const double a = frames == 1 ? 0.0 : std::sin(0.5 * M_PI * k / (frames - 1));
    f.shape = TrueShapeInImage(p, e, a, image_from_face);
    seq.frames.push_back(f);
  }
  return seq;
}

}  // namespace expcap::library::testing
