// Face segmentation by colour (paper 6.1 step 1) on generated images with a known face region:
// a skin-coloured, shaded, noisy ellipse with eyes, brows, nostrils and lips on a textured
// non-skin background. The truth mask is the filled ellipse (features inside belong to the face).
#include "expcap/capture/skin_segmentation.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "expcap/base/error.h"

namespace expcap::capture {
namespace {

struct SyntheticFace {
  cv::Mat bgr;
  cv::Mat truth;      // CV_8U, 255 inside the face ellipse
  cv::Rect box;       // bounding box of the ellipse
};

cv::Vec3b Scale(const cv::Vec3b& c, double s) {
  return cv::Vec3b(cv::saturate_cast<uchar>(c[0] * s), cv::saturate_cast<uchar>(c[1] * s),
                   cv::saturate_cast<uchar>(c[2] * s));
}

// Background: blue/green/grey stripes and blobs with noise; chroma far from any skin tone.
cv::Mat Background(int width, int height, std::mt19937& rng) {
  cv::Mat bg(height, width, CV_8UC3);
  std::uniform_real_distribution<double> phase(0, 6.28);
  const double p1 = phase(rng), p2 = phase(rng);
  std::normal_distribution<double> noise(0.0, 6.0);
  for (int y = 0; y < height; ++y) {
    auto* row = bg.ptr<cv::Vec3b>(y);
    for (int x = 0; x < width; ++x) {
      const double a = 0.5 + 0.5 * std::sin(0.07 * x + p1) * std::cos(0.05 * y + p2);
      const double grey = 60 + 120 * (0.5 + 0.5 * std::sin(0.2 * x + 0.1 * y));
      const double b = a * 170 + (1 - a) * grey + noise(rng);
      const double g = a * 120 + (1 - a) * grey + noise(rng);
      const double r = a * 40 + (1 - a) * grey + noise(rng);
      row[x] = cv::Vec3b(cv::saturate_cast<uchar>(b), cv::saturate_cast<uchar>(g), cv::saturate_cast<uchar>(r));
    }
  }
  return bg;
}

SyntheticFace MakeFace(int width, int height, cv::Point2d centre, cv::Size2d axes, double angle_deg,
                       const cv::Vec3b& skin, uint32_t seed) {
  std::mt19937 rng(seed);
  SyntheticFace f;
  f.bgr = Background(width, height, rng);
  f.truth = cv::Mat::zeros(height, width, CV_8U);
  const cv::RotatedRect ellipse(cv::Point2f(static_cast<float>(centre.x), static_cast<float>(centre.y)),
                                cv::Size2f(static_cast<float>(2 * axes.width), static_cast<float>(2 * axes.height)),
                                static_cast<float>(angle_deg));
  cv::ellipse(f.truth, ellipse, cv::Scalar(255), cv::FILLED, cv::LINE_8);
  // Skin with left-to-right shading (0.8..1.1) and pixel noise.
  std::normal_distribution<double> noise(0.0, 4.0);
  for (int y = 0; y < height; ++y) {
    const auto* in = f.truth.ptr<unsigned char>(y);
    auto* row = f.bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < width; ++x) {
      if (!in[x]) continue;
      const double shade = 0.8 + 0.3 * (x - (centre.x - axes.width)) / (2 * axes.width);
      const cv::Vec3b c = Scale(skin, shade);
      row[x] = cv::Vec3b(cv::saturate_cast<uchar>(c[0] + noise(rng)), cv::saturate_cast<uchar>(c[1] + noise(rng)),
                         cv::saturate_cast<uchar>(c[2] + noise(rng)));
    }
  }
  // Features, in the ellipse's own frame (u right, v down, units of the axes).
  const double a = angle_deg * CV_PI / 180.0;
  auto at = [&](double u, double v) {
    const double x = u * axes.width, y = v * axes.height;
    return cv::Point(static_cast<int>(std::lround(centre.x + x * std::cos(a) - y * std::sin(a))),
                     static_cast<int>(std::lround(centre.y + x * std::sin(a) + y * std::cos(a))));
  };
  const int ex = static_cast<int>(axes.width * 0.18), ey = static_cast<int>(axes.height * 0.07);
  for (double side : {-0.4, 0.4}) {
    cv::ellipse(f.bgr, at(side, -0.2), cv::Size(ex, ey), angle_deg, 0, 360, cv::Scalar(245, 245, 245), cv::FILLED);
    cv::circle(f.bgr, at(side, -0.2), ey, cv::Scalar(60, 40, 30), cv::FILLED);
    cv::line(f.bgr, at(side - 0.2, -0.38), at(side + 0.2, -0.4), cv::Scalar(30, 35, 45),
             std::max(2, ey / 2));
    cv::circle(f.bgr, at(side * 0.3, 0.2), std::max(1, ey / 2), cv::Scalar(40, 40, 70), cv::FILLED);
  }
  cv::ellipse(f.bgr, at(0, 0.5), cv::Size(static_cast<int>(axes.width * 0.32), static_cast<int>(axes.height * 0.08)),
              angle_deg, 0, 360, cv::Scalar(90, 80, 170), cv::FILLED);
  cv::line(f.bgr, at(-0.3, 0.5), at(0.3, 0.5), cv::Scalar(30, 20, 60), 2);
  f.box = cv::boundingRect(f.truth);
  return f;
}

double IoU(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat inter, uni;
  cv::bitwise_and(a, b, inter);
  cv::bitwise_or(a, b, uni);
  return static_cast<double>(cv::countNonZero(inter)) / std::max(1, cv::countNonZero(uni));
}

TEST(SkinSegmentation, LearnedModelRecoversFaceEllipse) {
  const SyntheticFace f = MakeFace(640, 480, {320, 250}, {110, 145}, 0.0, {130, 160, 210}, 1);
  const SkinModel model = SkinModel::Learn(f.bgr, f.box);
  const FaceMask mask = SegmentFace(f.bgr, model);
  ASSERT_TRUE(mask.face_present);
  EXPECT_GT(IoU(mask.mask, f.truth), 0.9);
  EXPECT_EQ(mask.mask.size(), f.bgr.size());
  // Box within a few pixels of the truth box (reduced-resolution work: 4 px at 640 wide).
  EXPECT_NEAR(mask.box.x, f.box.x, 6);
  EXPECT_NEAR(mask.box.y, f.box.y, 6);
  EXPECT_NEAR(mask.box.width, f.box.width, 10);
  EXPECT_NEAR(mask.box.height, f.box.height, 10);
  EXPECT_NEAR(mask.skin_fraction, cv::countNonZero(f.truth) / double(f.truth.total()), 0.02);
  // Eyes, brows and lips were not learned as skin: the model centre stays on the skin tone.
  cv::Mat ycrcb;
  cv::Mat px(1, 1, CV_8UC3, cv::Scalar(130 * 0.95, 160 * 0.95, 210 * 0.95));
  cv::cvtColor(px, ycrcb, cv::COLOR_BGR2YCrCb);
  EXPECT_NEAR(model.mean()[0], ycrcb.at<cv::Vec3b>(0, 0)[1], 3.0);
  EXPECT_NEAR(model.mean()[1], ycrcb.at<cv::Vec3b>(0, 0)[2], 3.0);
}

// Property over random faces: position, size, tilt and skin tone (dark to light); both the learned
// and the generic model recover the ellipse.
TEST(SkinSegmentation, RandomFacesLearnedAndGeneric) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(0, 1);
  const SkinModel generic = SkinModel::Generic();
  for (int trial = 0; trial < 12; ++trial) {
    const int width = trial % 2 ? 640 : 400, height = trial % 2 ? 480 : 300;
    const double ax = (0.12 + 0.1 * u(rng)) * width;
    const double ay = ax * (1.15 + 0.2 * u(rng));
    const cv::Point2d c(ax + 10 + u(rng) * (width - 2 * ax - 20), ay + 10 + u(rng) * (height - 2 * ay - 20));
    const double t = u(rng);  // skin tone, dark .. light
    const cv::Vec3b skin(static_cast<uchar>(60 + 120 * t), static_cast<uchar>(85 + 115 * t),
                         static_cast<uchar>(130 + 110 * t));
    const SyntheticFace f = MakeFace(width, height, c, {ax, ay}, -15 + 30 * u(rng), skin, 100u + trial);
    SCOPED_TRACE("trial " + std::to_string(trial));
    const FaceMask learned = SegmentFace(f.bgr, SkinModel::Learn(f.bgr, f.box));
    ASSERT_TRUE(learned.face_present);
    EXPECT_GT(IoU(learned.mask, f.truth), 0.9);
    const FaceMask prior = SegmentFace(f.bgr, generic);
    ASSERT_TRUE(prior.face_present);
    EXPECT_GT(IoU(prior.mask, f.truth), 0.9);
  }
}

TEST(SkinSegmentation, LearnFromPolygonMatchesBox) {
  const SyntheticFace f = MakeFace(640, 480, {300, 240}, {100, 130}, 10.0, {120, 150, 200}, 3);
  std::vector<cv::Point2f> polygon;
  for (int k = 0; k < 24; ++k) {
    const double a = 2 * CV_PI * k / 24;
    polygon.emplace_back(static_cast<float>(300 + 95 * std::cos(a)), static_cast<float>(240 + 125 * std::sin(a)));
  }
  const SkinModel from_polygon = SkinModel::LearnFromPolygon(f.bgr, polygon);
  const SkinModel from_box = SkinModel::Learn(f.bgr, f.box);
  EXPECT_NEAR(from_polygon.mean()[0], from_box.mean()[0], 2.0);
  EXPECT_NEAR(from_polygon.mean()[1], from_box.mean()[1], 2.0);
  EXPECT_GT(IoU(SegmentFace(f.bgr, from_polygon).mask, f.truth), 0.9);
}

TEST(SkinSegmentation, NoFaceGivesFacePresentFalse) {
  std::mt19937 rng(7);
  const cv::Mat bg = Background(640, 480, rng);
  for (const SkinModel& model : {SkinModel::Generic(), SkinModel::FromGaussian({155, 105}, {9, 0, 0, 9})}) {
    const FaceMask mask = SegmentFace(bg, model);
    EXPECT_FALSE(mask.face_present);
    EXPECT_EQ(mask.box.area(), 0);
    EXPECT_EQ(cv::countNonZero(mask.mask), 0);
    EXPECT_EQ(mask.skin_fraction, 0.0);
  }
  const cv::Mat black = cv::Mat::zeros(480, 640, CV_8UC3);
  EXPECT_FALSE(SegmentFace(black, SkinModel::Generic()).face_present);
}

// The generic prior accepts the common skin tones but no grey, white or black (walls, shirts).
TEST(SkinSegmentation, GenericPriorRejectsNeutralColours) {
  const SkinModel generic = SkinModel::Generic();
  for (int v = 0; v <= 255; v += 5) {
    const cv::Mat grey(8, 8, CV_8UC3, cv::Scalar(v, v, v));
    EXPECT_EQ(cv::countNonZero(ClassifySkin(grey, generic)), 0) << "grey level " << v;
  }
  for (const cv::Scalar& skin : {cv::Scalar(60, 85, 130), cv::Scalar(130, 160, 210), cv::Scalar(180, 200, 240),
                                 cv::Scalar(90, 120, 170)}) {
    const cv::Mat patch(8, 8, CV_8UC3, skin);
    EXPECT_EQ(cv::countNonZero(ClassifySkin(patch, generic)), 64) << skin;
  }
}

TEST(SkinSegmentation, PreviousBoxPicksNearbyComponent) {
  // Two faces; the larger on the left. Without a hint the larger wins; with the previous box on
  // the smaller one, the smaller one is returned.
  SyntheticFace big = MakeFace(640, 480, {170, 240}, {110, 140}, 0.0, {130, 160, 210}, 5);
  const SyntheticFace small = MakeFace(640, 480, {500, 240}, {70, 90}, 0.0, {130, 160, 210}, 6);
  small.bgr.copyTo(big.bgr, small.truth);
  const SkinModel model = SkinModel::Learn(big.bgr, big.box);
  const FaceMask largest = SegmentFace(big.bgr, model);
  EXPECT_GT(IoU(largest.mask, big.truth), 0.9);
  const FaceMask near = SegmentFace(big.bgr, model, {}, small.box);
  EXPECT_GT(IoU(near.mask, small.truth), 0.9);
}

TEST(SkinSegmentation, HolesAreFilled) {
  const SyntheticFace f = MakeFace(640, 480, {320, 240}, {110, 140}, 0.0, {130, 160, 210}, 8);
  const SkinModel model = SkinModel::Learn(f.bgr, f.box);
  // Raw classification leaves the eyes and mouth out; the face mask has them.
  const cv::Mat raw = ClassifySkin(f.bgr, model);
  const cv::Point eye(static_cast<int>(320 - 0.4 * 110), static_cast<int>(240 - 0.2 * 140));
  EXPECT_EQ(raw.at<unsigned char>(eye), 0);
  const FaceMask mask = SegmentFace(f.bgr, model);
  EXPECT_EQ(mask.mask.at<unsigned char>(eye), 255);
  EXPECT_EQ(mask.mask.at<unsigned char>(cv::Point(320, static_cast<int>(240 + 0.5 * 140))), 255);
  SegmentOptions no_fill;
  no_fill.fill_holes = false;
  no_fill.convex_hull = false;
  EXPECT_EQ(SegmentFace(f.bgr, model, no_fill).mask.at<unsigned char>(eye), 0);
}

TEST(SkinSegmentation, SkinFractionInBox) {
  const SyntheticFace f = MakeFace(640, 480, {320, 240}, {110, 140}, 0.0, {130, 160, 210}, 9);
  const SkinModel model = SkinModel::Learn(f.bgr, f.box);
  const cv::Rect cheek(320 + 20, 240 + 5, 40, 30);
  EXPECT_GT(SkinFractionInBox(f.bgr, model, cheek), 0.95);
  EXPECT_LT(SkinFractionInBox(f.bgr, model, cv::Rect(5, 5, 80, 80)), 0.05);
  EXPECT_EQ(SkinFractionInBox(f.bgr, model, cv::Rect(700, 500, 10, 10)), 0.0);
  // Agrees with the full classification on the face box.
  const double full = cv::countNonZero(ClassifySkin(f.bgr, model)(f.box)) / double(f.box.area());
  EXPECT_NEAR(SkinFractionInBox(f.bgr, model, f.box), full, 0.03);
}

TEST(SkinSegmentation, BadInputIsError) {
  const SkinModel model = SkinModel::Generic();
  EXPECT_THROW(SegmentFace(cv::Mat(), model), Error);
  EXPECT_THROW(SegmentFace(cv::Mat::zeros(10, 10, CV_8UC1), model), Error);
  EXPECT_THROW(SegmentFace(cv::Mat::zeros(10, 10, CV_32FC3), model), Error);
  const cv::Mat img(100, 100, CV_8UC3, cv::Scalar(130, 160, 210));
  EXPECT_THROW(SkinModel::Learn(img, cv::Rect(200, 200, 20, 20)), Error);
  EXPECT_THROW(SkinModel::Learn(img, cv::Rect(0, 0, 0, 0)), Error);
  EXPECT_THROW(SkinModel::Learn(cv::Mat::zeros(100, 100, CV_8UC3), cv::Rect(10, 10, 50, 50)), Error)
      << "all pixels too dark to learn from";
  EXPECT_THROW(SkinModel::LearnFromPolygon(img, {{1, 1}, {2, 2}}), Error);
  EXPECT_THROW(SkinModel::LearnFromPolygon(img, {{1, 1}, {50, NAN}, {2, 60}}), Error);
  EXPECT_THROW(SkinModel::FromGaussian({150, 110}, {1, 2, 2, 1}), Error);
  SegmentOptions bad;
  bad.work_max_side = 8;
  EXPECT_THROW(SegmentFace(img, model, bad), Error);
  SkinModelOptions bad_model;
  bad_model.inner_fraction = 0;
  EXPECT_THROW(SkinModel::Learn(img, cv::Rect(0, 0, 50, 50), bad_model), Error);
  try {
    SkinModel::Learn(img, cv::Rect(200, 200, 20, 20));
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("outside"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace expcap::capture
