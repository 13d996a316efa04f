// The expression file: round trip and strict reading.
#include "expcap/averaging/expression.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "expcap/base/error.h"
#include "test_support.h"

namespace expcap::averaging {
namespace {

Expression Example() {
  Expression e;
  e.name = "happiness";
  e.kind = ExpressionKind::kAverage;
  e.fps = 20;
  e.alignment = "linear";
  e.neutral_in_canonical = landmarks::Shape::Zero();
  for (int i = 0; i < landmarks::kNumPoints; ++i) e.neutral_in_canonical[i] = {0.01 * i, -0.02 * i};
  for (int k = 0; k < 5; ++k) {
    e.mean_displacement.push_back(landmarks::Shape::Zero() * 0.0 + e.neutral_in_canonical * (0.1 * k));
    e.stddev_displacement.push_back(e.neutral_in_canonical * (0.01 * k));
  }
  e.apex_index = 4;
  Contributor c;
  c.person = "ann";
  c.video = "a.mp4";
  c.video_sha256 = std::string(64, 'b');
  c.first_frame = 3;
  c.apex_frame = 9;
  c.last_frame = 20;
  c.normalization = "triangle";
  c.tracker_settings = R"({"block":15})";
  e.contributors = {c};
  e.settings_json = R"({"alignment":"linear"})";
  return e;
}

TEST(ExpressionFile, RoundTrip) {
  const Expression e = Example();
  expcap::testing::TempDir dir;
  WriteExpressionJson(e, dir / "e.json");
  const Expression r = ReadExpressionJson(dir / "e.json");
  EXPECT_EQ(r.name, "happiness");
  EXPECT_EQ(r.kind, ExpressionKind::kAverage);
  EXPECT_EQ(r.apex_index, 4);
  EXPECT_EQ(r.fps, 20);
  ASSERT_EQ(r.num_frames(), 5);
  EXPECT_EQ(r.contributors.at(0).video_sha256, e.contributors[0].video_sha256);
  EXPECT_EQ(r.contributors.at(0).tracker_settings, R"({"block":15})");
  EXPECT_EQ(r.contributors.at(0).last_frame, 20);
  for (int k = 0; k < 5; ++k) {
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      EXPECT_EQ(r.mean_displacement[static_cast<size_t>(k)][i], e.mean_displacement[static_cast<size_t>(k)][i]);
      EXPECT_EQ(r.stddev_displacement[static_cast<size_t>(k)][i], e.stddev_displacement[static_cast<size_t>(k)][i]);
    }
  }
  EXPECT_NEAR((r.MeanShapeInCanonical(2)[10] - (e.neutral_in_canonical[10] * 1.2)).norm(), 0, 1e-12);
}

TEST(ExpressionFile, MalformedFilesAreErrors) {
  const std::string good = ExpressionToJsonText(Example());
  auto expect_error = [](const std::string& text, const std::string& needle) {
    try {
      ExpressionFromJsonText(text, "x.json");
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error("{", "not valid JSON");
  expect_error(R"({"format":"expcap-motion","version":1})", "expcap-expression");
  nlohmann::json j = nlohmann::json::parse(good);
  j["stddev_displacement"].erase(0);
  expect_error(j.dump(), "stddev frames");
  j = nlohmann::json::parse(good);
  j["kind"] = "median";
  expect_error(j.dump(), "kind");
  j = nlohmann::json::parse(good);
  j["apex_index"] = 7;
  expect_error(j.dump(), "apex_index");
  j = nlohmann::json::parse(good);
  j["mean_displacement"][1][3] = nullptr;
  expect_error(j.dump(), "mean_displacement[1][3]");
  expcap::testing::TempDir dir;
  EXPECT_THROW(ReadExpressionJson(dir / "none.json"), Error);
}

}  // namespace
}  // namespace expcap::averaging
