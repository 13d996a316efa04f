// The still-image landmarks CSV: exact round trip (quoted names too) and strict, located errors.
#include "expcap/landmarks/image_landmarks.h"

#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "test_support.h"

namespace expcap::landmarks {
namespace {

Shape RandomShape(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1000.0, 1000.0);
  Shape s;
  for (int i = 0; i < kNumPoints; ++i) s[i] = {u(rng), u(rng)};
  return s;
}

TEST(LandmarksCsv, RoundTripIsExactIncludingQuotedNamesAndFailures) {
  std::mt19937 rng(1);
  std::vector<ImageLandmarks> rows = {{"a.png", true, RandomShape(rng)},
                                      {"with,comma \"and quote\".jpg", true, RandomShape(rng)},
                                      {"noface.png", false, Shape()}};
  testing::TempDir dir;
  WriteLandmarksCsv(rows, dir / "l.csv");
  EXPECT_TRUE(IsLandmarksCsv(dir / "l.csv"));
  const auto back = ReadLandmarksCsv(dir / "l.csv");
  ASSERT_EQ(back.size(), 3u);
  for (size_t r = 0; r < 3; ++r) {
    EXPECT_EQ(back[r].image, rows[r].image);
    EXPECT_EQ(back[r].success, rows[r].success);
    if (rows[r].success) {
      for (int i = 0; i < kNumPoints; ++i) EXPECT_EQ(back[r].shape[i], rows[r].shape[i]);
    }
  }
  EXPECT_FALSE(back[2].shape.AllFinite());
}

TEST(LandmarksCsv, MalformedFilesAreRefusedWithLineAndField) {
  std::mt19937 rng(2);
  testing::TempDir dir;
  WriteLandmarksCsv({{"a.png", true, RandomShape(rng)}}, dir / "good.csv");
  std::ifstream in(dir / "good.csv");
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  auto expect_error = [&](const std::string& text, const std::string& needle) {
    std::ofstream(dir / "bad.csv") << text;
    try {
      ReadLandmarksCsv(dir / "bad.csv");
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error("", "empty file");
  expect_error("frame,timestamp\n", "header has 2 columns");
  std::string bad = row;
  bad.replace(bad.find(",1,") + 3, 1, "x");
  expect_error(header + "\n" + bad + "\n", ":2: field x_0: not a number");
  expect_error(header + "\n" + row.substr(0, row.size() / 2) + "\n", "truncated file");
  std::string two = row;
  two.replace(two.find(",1,"), 3, ",2,");
  expect_error(header + "\n" + two + "\n", "field success");
  EXPECT_FALSE(IsLandmarksCsv(dir / "missing.csv"));
}

}  // namespace
}  // namespace expcap::landmarks
