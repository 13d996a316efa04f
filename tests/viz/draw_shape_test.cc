// DrawShape colours the pixels at the points and along each part's contour (closed parts closed,
// open parts open), skips non-finite points and draws the reference shape in its own colour.
#include "expcap/viz/draw_shape.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "expcap/base/error.h"

namespace expcap::viz {
namespace {

using landmarks::kAllParts;
using landmarks::kNumPoints;
using landmarks::Part;
using landmarks::PartPoints;
using landmarks::Shape;

// Each part on its own circle (radius 60) in a cell of a 3 x 3 grid of 200 px cells, spread over
// 300 degrees, so the chord from its last point back to its first is well away from the others.
Shape TestShape(double dx = 0) {
  Shape s;
  int cell = 0;
  for (Part p : kAllParts) {
    const auto idx = PartPoints(p);
    const double cx = 100 + 200 * (cell % 3) + dx, cy = 100 + 200 * (cell / 3);
    for (size_t k = 0; k < idx.size(); ++k) {
      const double a = (300.0 * static_cast<double>(k) / static_cast<double>(idx.size() - 1)) * M_PI / 180.0;
      s[idx[k]] = {cx + 60 * std::cos(a), cy + 60 * std::sin(a)};
    }
    ++cell;
  }
  return s;
}

cv::Vec3b At(const cv::Mat& img, const Eigen::Vector2d& p) {
  return img.at<cv::Vec3b>(static_cast<int>(std::lround(p.y())), static_cast<int>(std::lround(p.x())));
}

bool Near(const cv::Vec3b& px, const cv::Scalar& c, int tol) {
  for (int ch = 0; ch < 3; ++ch) {
    if (std::abs(px[ch] - static_cast<int>(c[ch])) > tol) return false;
  }
  return true;
}

TEST(DrawShape, ColoursPointsAndContoursPerPart) {
  cv::Mat img(600, 600, CV_8UC3, cv::Scalar(0, 0, 0));
  const Shape s = TestShape();
  DrawShapeOptions o;
  o.line_width = 3;
  DrawShape(img, s, o);
  for (Part p : kAllParts) {
    SCOPED_TRACE(std::string(landmarks::PartName(p)));
    const auto idx = PartPoints(p);
    const cv::Scalar colour = PartColour(p);
    for (int i : idx) EXPECT_TRUE(Near(At(img, s[i]), colour, 2)) << "point " << i;
    for (size_t k = 0; k + 1 < idx.size(); ++k) {
      const Eigen::Vector2d mid = 0.5 * (s[idx[k]] + s[idx[k + 1]]);
      EXPECT_TRUE(Near(At(img, mid), colour, 40)) << "segment " << idx[k];
    }
    // The closing chord: drawn for eyes and mouth, not for the jaw, brows and nose.
    const Eigen::Vector2d closing = 0.5 * (s[idx.front()] + s[idx.back()]);
    if (landmarks::PartIsClosed(p)) {
      EXPECT_TRUE(Near(At(img, closing), colour, 40));
    } else {
      EXPECT_TRUE(Near(At(img, closing), cv::Scalar(0, 0, 0), 0));
    }
  }
  // Background far from every part stays untouched.
  EXPECT_TRUE(Near(img.at<cv::Vec3b>(100, 100), cv::Scalar(0, 0, 0), 0));  // a circle centre
  EXPECT_TRUE(Near(img.at<cv::Vec3b>(599, 599), cv::Scalar(0, 0, 0), 0));
}

TEST(DrawShape, PartColoursAreDistinctForNeighbouringParts) {
  EXPECT_NE(PartColour(Part::kJaw), PartColour(Part::kMouth));
  EXPECT_NE(PartColour(Part::kEyeLeft), PartColour(Part::kBrowLeft));
  EXPECT_NE(PartColour(Part::kNose), PartColour(Part::kMouth));
}

TEST(DrawShape, SkipsNonFinitePointsAndTheirSegments) {
  cv::Mat img(600, 600, CV_8UC3, cv::Scalar(0, 0, 0));
  Shape s = TestShape();
  const int lost = PartPoints(Part::kMouth)[3];
  const Eigen::Vector2d where = s[lost];
  s[lost] = {NAN, 5.0};
  DrawShapeOptions o;
  o.line_width = 3;
  DrawShape(img, s, o);
  EXPECT_TRUE(Near(At(img, where), cv::Scalar(0, 0, 0), 0));
  // A whole lost frame draws nothing; points far outside the image do not crash.
  cv::Mat empty(100, 100, CV_8UC3, cv::Scalar(0, 0, 0));
  DrawShape(empty, Shape());
  Shape far;  // NaN but for two points far outside the image, joined by a jaw segment
  far[0] = {1e300, -1e300};
  far[1] = {-1e9, 3e9};
  DrawShape(empty, far);
  EXPECT_EQ(cv::countNonZero(empty.reshape(1)), 0);
}

TEST(DrawShape, ReferenceIsDrawnInItsOwnColourAndShapeOnTop) {
  cv::Mat img(600, 700, CV_8UC3, cv::Scalar(0, 0, 0));
  const Shape shape = TestShape();
  const Shape reference = TestShape(25);  // shifted 25 px right
  DrawShapeWithReference(img, shape, reference, DrawShapeOptions{}, cv::Scalar(255, 255, 255));
  int ref_white = 0;
  for (int i = 0; i < kNumPoints; ++i) {
    EXPECT_TRUE(Near(At(img, shape[i]), PartColour(landmarks::Point(i).part), 2)) << i;
    if (Near(At(img, reference[i]), cv::Scalar(255, 255, 255), 2)) ++ref_white;
  }
  // Reference points are white unless the shape's own drawing passes over them.
  EXPECT_GE(ref_white, kNumPoints - 8);
}

TEST(DrawShape, SingleColourAndLabels) {
  cv::Mat plain(600, 600, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat labelled = plain.clone();
  DrawShapeOptions o;
  o.colour = cv::Scalar(0, 255, 255);
  DrawShape(plain, TestShape(), o);
  for (int i = 0; i < kNumPoints; ++i) EXPECT_TRUE(Near(At(plain, TestShape()[i]), *o.colour, 2));
  o.labels = true;
  DrawShape(labelled, TestShape(), o);
  EXPECT_GT(cv::countNonZero(labelled.reshape(1)), cv::countNonZero(plain.reshape(1)) + 500);
}

TEST(DrawShape, RefusesUnusableImagesAndOptions) {
  cv::Mat gray(100, 100, CV_8UC1, cv::Scalar(0));
  cv::Mat none;
  EXPECT_THROW(DrawShape(gray, TestShape()), Error);
  EXPECT_THROW(DrawShape(none, TestShape()), Error);
  cv::Mat img(100, 100, CV_8UC3);
  DrawShapeOptions bad;
  bad.point_radius = 0;
  EXPECT_THROW(DrawShape(img, TestShape(), bad), Error);
}

}  // namespace
}  // namespace expcap::viz
