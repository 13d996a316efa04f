// Motion: neutral choice, invalid frames, interpolation, errors and the motion file.
#include "expcap/normalize/motion.h"

#include <cmath>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "expcap/base/error.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap::normalize {
namespace {

using landmarks::Shape;

// A recording of one generated person: frame k shows the expression at intensity[k], moved by
// a mild head motion, with Gaussian noise of `sigma` pixels on every point.
landmarks::ShapeSequence Recording(const samples::Person& person, samples::Expression e,
                                   const std::vector<double>& intensity, double sigma,
                                   uint64_t seed = 1) {
  std::mt19937 rng(static_cast<unsigned>(seed));
  // Unit normal scaled by sigma: std::normal_distribution requires a positive deviation (sigma may be 0).
  std::normal_distribution<double> noise(0.0, 1.0);
  landmarks::ShapeSequence seq;
  seq.meta.fps = 25;
  seq.meta.source = "generated.mp4";
  seq.meta.generator = "test";
  for (size_t k = 0; k < intensity.size(); ++k) {
    landmarks::FrameRecord f;
    f.frame_index = static_cast<int64_t>(k);
    f.timestamp_s = static_cast<double>(k) / 25.0;
    f.success = true;
    const double angle = 0.1 * std::sin(0.2 * static_cast<double>(k));
    landmarks::Affine2d head;
    head << std::cos(angle), -std::sin(angle), 300 + 5.0 * std::sin(0.1 * k),
        std::sin(angle), std::cos(angle), 200;
    Shape face = person.neutral_in_face +
                 samples::PersonExpressionDisplacement(person, e, intensity[k]);
    f.shape = landmarks::Apply(head, face);
    if (sigma > 0) {
      for (int i = 0; i < landmarks::kNumPoints; ++i) {
        f.shape[i] += sigma * Eigen::Vector2d(noise(rng), noise(rng));
      }
    }
    seq.frames.push_back(f);
  }
  return seq;
}

std::vector<double> Ramp(int frames, int rise_start, int rise_end) {
  std::vector<double> a(static_cast<size_t>(frames), 0.0);
  for (int k = 0; k < frames; ++k) {
    const double x = std::clamp(static_cast<double>(k - rise_start) / (rise_end - rise_start), 0.0, 1.0);
    a[static_cast<size_t>(k)] = x * x * (3 - 2 * x);
  }
  return a;
}

TEST(Motion, FirstFrameNeutralAndCanonicalShapes) {
  const samples::Person person = samples::MakePerson(1, 11);
  const auto track = Recording(person, samples::Expression::kHappiness, Ramp(30, 5, 20), 0.0);
  const Motion motion = ComputeMotion(track, {});
  ASSERT_EQ(motion.num_frames(), 30);
  EXPECT_EQ(motion.neutral_index, 0);
  EXPECT_EQ(motion.method, Method::kTriangle);
  EXPECT_NEAR(motion.fps(), 25.0, 1e-12);
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    EXPECT_NEAR(motion.frames[0].displacement[i].norm(), 0.0, 1e-12);
  }
  // Each frame's canonical shape is its image shape mapped by its own transform.
  for (int k = 0; k < 30; ++k) {
    const Shape mapped = landmarks::Apply(motion.frames[static_cast<size_t>(k)].canonical_from_image,
                                          track.frames[static_cast<size_t>(k)].shape);
    const Shape canonical = motion.ShapeInCanonical(k);
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      EXPECT_NEAR((mapped[i] - canonical[i]).norm(), 0.0, 1e-9);
    }
  }
  // The smile lifts the mouth corners: negative y in the canonical frame (y down).
  EXPECT_LT(motion.frames[25].displacement[landmarks::kMouthCornerLeft].y(), -0.05);
  EXPECT_LT(motion.frames[25].displacement[landmarks::kMouthCornerRight].y(), -0.05);
}

TEST(Motion, ChosenNeutralFrame) {
  const samples::Person person = samples::MakePerson(2, 12);
  auto track = Recording(person, samples::Expression::kSurprise, Ramp(30, 5, 20), 0.0);
  MotionOptions o;
  o.neutral.rule = NeutralRule::kFrame;
  o.neutral.frame = 25;  // apex: then the first frame moves by minus the expression
  const Motion m = ComputeMotion(track, o);
  EXPECT_EQ(m.neutral_index, 25);
  EXPECT_LT(m.frames[0].displacement[landmarks::kChin].y(), -0.1);  // jaw goes back up
  o.neutral.frame = 99;
  EXPECT_THROW(ComputeMotion(track, o), Error);
  track.frames[10].success = false;
  o.neutral.frame = 10;
  try {
    ComputeMotion(track, o);
    FAIL() << "an untracked neutral frame must be refused";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("10"), std::string::npos) << e.what();
  }
}

TEST(Motion, AutoNeutralFindsTheCalmNeutralStretch) {
  const samples::Person person = samples::MakePerson(3, 13);
  // Held smile (calm too) for 15 frames, relaxing until 30, then 50 neutral frames.
  std::vector<double> a(80, 0.0);
  for (int k = 0; k < 80; ++k) {
    const double x = std::clamp((30.0 - k) / 15.0, 0.0, 1.0);
    a[static_cast<size_t>(k)] = x * x * (3 - 2 * x);
  }
  const auto track = Recording(person, samples::Expression::kHappiness, a, 0.3, 5);
  MotionOptions o;
  o.neutral.rule = NeutralRule::kAuto;
  const Motion m = ComputeMotion(track, o);
  EXPECT_GE(m.neutral_index, 30);
  // The chosen face is the true neutral up to the noise (0.3 px on a ~100 px IOD).
  const Shape neutral_in_image = track.frames[static_cast<size_t>(m.neutral_index)].shape;
  const Shape truth_canonical = landmarks::Apply(TriangleCanonicalFromImage(neutral_in_image),
                                                 neutral_in_image);
  EXPECT_LT(NormalizedMeanError(m.neutral_in_canonical, truth_canonical), 0.01);
  const Motion first = ComputeMotion(track, {});
  EXPECT_EQ(first.neutral_index, 0);
}

TEST(Motion, UntrackedFramesStayInvalidUnlessInterpolated) {
  const samples::Person person = samples::MakePerson(4, 14);
  auto track = Recording(person, samples::Expression::kHappiness, Ramp(40, 5, 30), 0.0);
  for (int k : {10, 11, 12, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39}) {
    track.frames[static_cast<size_t>(k)].success = false;
    track.frames[static_cast<size_t>(k)].shape = Shape();  // NaN
  }
  const Motion plain = ComputeMotion(track, {});
  EXPECT_FALSE(plain.frames[11].valid);
  EXPECT_FALSE(std::isfinite(plain.frames[11].displacement[0].x()));
  MotionOptions o;
  o.interpolate_invalid = true;
  o.max_gap_s = 0.2;  // 5 frames
  const Motion filled = ComputeMotion(track, o);
  EXPECT_TRUE(filled.frames[11].valid);
  EXPECT_TRUE(filled.frames[11].interpolated);
  EXPECT_FALSE(filled.frames[9].interpolated);
  // Midway between frames 9 and 13.
  const Shape expected = (filled.frames[9].displacement + filled.frames[13].displacement) * 0.5;
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    EXPECT_NEAR((filled.frames[11].displacement[i] - expected[i]).norm(), 0, 1e-12);
  }
  // A gap at the end has no right neighbour: stays invalid.
  EXPECT_FALSE(filled.frames[35].valid);
}

TEST(Motion, BadTracksAreErrors) {
  const samples::Person person = samples::MakePerson(5, 15);
  auto track = Recording(person, samples::Expression::kAnger, Ramp(10, 2, 8), 0.0);
  auto nan = track;
  nan.frames[4].shape[17].x() = std::numeric_limits<double>::quiet_NaN();
  try {
    ComputeMotion(nan, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("point 17"), std::string::npos) << e.what();
  }
  auto none = track;
  for (auto& f : none.frames) f.success = false;
  EXPECT_THROW(ComputeMotion(none, {}), Error);
  auto canonical = track;
  canonical.meta.coordinate_frame = "canonical";
  EXPECT_THROW(ComputeMotion(canonical, {}), Error);
  landmarks::ShapeSequence empty;
  EXPECT_THROW(ComputeMotion(empty, {}), Error);
  // A collapsed face in a frame (all points on one spot).
  auto collapsed = track;
  for (int i = 0; i < landmarks::kNumPoints; ++i) collapsed.frames[3].shape[i] = {5, 5};
  EXPECT_THROW(ComputeMotion(collapsed, {}), Error);
}

TEST(MotionFile, RoundTripKeepsEverything) {
  const samples::Person person = samples::MakePerson(6, 16);
  auto track = Recording(person, samples::Expression::kFear, Ramp(20, 3, 15), 0.5);
  track.frames[7].success = false;
  track.meta.settings_json = R"({"tracker":"dlib"})";
  MotionOptions o;
  o.normalize.method = Method::kSimilarity;
  Motion m = ComputeMotion(track, o);
  m.source_track = "t.csv";
  m.source_track_sha256 = std::string(64, 'a');
  m.generator = "expcap test";
  expcap::testing::TempDir dir;
  WriteMotionJson(m, dir / "m.json");
  const Motion r = ReadMotionJson(dir / "m.json");
  EXPECT_EQ(r.method, Method::kSimilarity);
  EXPECT_EQ(r.neutral_index, m.neutral_index);
  EXPECT_EQ(r.source_track, "t.csv");
  EXPECT_EQ(r.source_track_sha256, m.source_track_sha256);
  EXPECT_EQ(r.source.source, "generated.mp4");
  EXPECT_EQ(r.source.settings_json, R"({"tracker":"dlib"})");
  EXPECT_EQ(r.normalize_options.stable_points, m.normalize_options.stable_points);
  ASSERT_EQ(r.num_frames(), m.num_frames());
  EXPECT_FALSE(r.frames[7].valid);
  for (int k = 0; k < m.num_frames(); ++k) {
    if (!m.frames[static_cast<size_t>(k)].valid) continue;
    EXPECT_LT((r.frames[static_cast<size_t>(k)].canonical_from_image -
               m.frames[static_cast<size_t>(k)].canonical_from_image).norm(), 1e-12);
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      EXPECT_NEAR((r.frames[static_cast<size_t>(k)].displacement[i] -
                   m.frames[static_cast<size_t>(k)].displacement[i]).norm(), 0, 1e-12);
    }
  }
}

TEST(MotionFile, MalformedFilesAreErrors) {
  const samples::Person person = samples::MakePerson(7, 17);
  const Motion m =
      ComputeMotion(Recording(person, samples::Expression::kHappiness, Ramp(8, 1, 6), 0), {});
  const std::string good = MotionToJsonText(m);
  auto expect_error = [](const std::string& text, const std::string& needle) {
    try {
      MotionFromJsonText(text, "bad.json");
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
    }
  };
  expect_error(good.substr(0, good.size() / 2), "not valid JSON");
  expect_error(R"({"format":"expcap-shapes","version":1})", "expcap-motion");
  std::string future = good;
  future.replace(future.find("\"version\": 1"), 12, "\"version\": 9");
  expect_error(future, "version 9");
  nlohmann::json j = nlohmann::json::parse(good);
  j["frames"][2]["displacement"][5] = {1.0};
  expect_error(j.dump(), "frames[2].displacement[5]");
  j = nlohmann::json::parse(good);
  j["frames"][1].erase("valid");
  expect_error(j.dump(), "frames[1].valid");
  j = nlohmann::json::parse(good);
  j["neutral"]["shape"].erase(0);
  expect_error(j.dump(), "59 points");
  expcap::testing::TempDir dir;
  EXPECT_THROW(ReadMotionJson(dir / "missing.json"), Error);
}

}  // namespace
}  // namespace expcap::normalize
