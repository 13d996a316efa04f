// Drawing an animation: one page transform for every frame, the whole motion on the page, the
// hair carried with the head, the input beside the drawing.
#include "expcap/animation/render.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "expcap/base/error.h"
#include "test_faces.h"

namespace expcap::animation {
namespace {

using landmarks::Shape;

// A surprise (the jaw drops, the brows rise) on a generated face with a synthetic head roll.
Animation Surprise() {
  const Shape face_c = testing::CanonicalFace(8, 80);
  landmarks::Affine2d image_from_canonical;
  image_from_canonical << 150, 0, 300, 0, 150, 220;
  const Shape face = landmarks::Apply(image_from_canonical, face_c);
  const auto e = testing::RampExpression(samples::Expression::kSurprise, 21, 10, face_c);
  HeadMotion head;
  head.neutral_canonical_from_image = landmarks::Inverse(image_from_canonical);
  for (int k = 0; k < 21; ++k) {
    const double a = 0.15 * std::sin(0.3 * k);
    landmarks::Affine2d r;  // roll about the face centre, image pixels
    r << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0;
    const Eigen::Vector2d c(300, 220);
    r.col(2) = c - r.leftCols<2>() * c;
    head.image_from_neutral_image.push_back(r);
  }
  AnimateOptions o;
  o.head_motion = 1;
  return Animate(e, face, face, o, &head);
}

TEST(AnimationRenderer, EveryFrameFitsOnePageAndTheHairMovesWithTheHead) {
  const Animation a = Surprise();
  // A hair cap above the brows, in image pixels.
  viz::MaskLayer hair;
  hair.mask = cv::Mat::zeros(480, 640, CV_8U);
  cv::ellipse(hair.mask, {300, 130}, {110, 50}, 0, 180, 360, cv::Scalar(255), cv::FILLED);
  viz::FaceDrawingOptions o;
  o.width_px = o.height_px = 256;
  const AnimationRenderer renderer(a, o, hair);
  for (const AnimationFrame& f : a.frames) {
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      const Eigen::Vector2d p = landmarks::Apply(renderer.page_from_image(), f.in_image[i]);
      EXPECT_GE(p.x(), 0);
      EXPECT_LE(p.x(), 256);
      EXPECT_GE(p.y(), 0);
      EXPECT_LE(p.y(), 256);
    }
  }
  const cv::Mat first = renderer.Render(0);
  ASSERT_EQ(first.type(), CV_8UC3);
  EXPECT_EQ(first.size(), cv::Size(256, 256));
  // The hair's dark area stays about the same as the head rolls, and its centre turns with it.
  auto dark = [](const cv::Mat& bgr) {
    cv::Mat grey, mask;
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    cv::threshold(grey, mask, 60, 255, cv::THRESH_BINARY_INV);
    return mask;
  };
  const cv::Mat peak = renderer.Render(5);  // roll 0.15 sin(1.5): about 8.5 degrees
  const double area0 = cv::countNonZero(dark(first)), area5 = cv::countNonZero(dark(peak));
  EXPECT_GT(area0, 500);
  EXPECT_NEAR(area5 / area0, 1.0, 0.15);
  const cv::Moments m0 = cv::moments(dark(first), true), m5 = cv::moments(dark(peak), true);
  EXPECT_GT(std::abs(m5.m10 / m5.m00 - m0.m10 / m0.m00), 2.0);  // pixels: it moved
  // Beside an input frame: the frame scaled to the page height, on the left.
  const cv::Mat input(128, 160, CV_8UC3, cv::Scalar(0, 128, 0));
  const cv::Mat side = renderer.Render(3, input);
  EXPECT_EQ(side.size(), cv::Size(320 + 256, 256));
  EXPECT_THROW(renderer.Render(21), Error);
}

}  // namespace
}  // namespace expcap::animation
