// Hair: extraction on generated faces against the generator's own hair region (IoU); the warp reproduces affine changes exactly, carries the jaw and
// brow points onto the caricature's, and is the identity for the same face.
#include "expcap/caricature/hair.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/LU>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "expcap/base/error.h"
#include "expcap/samples/synthetic.h"

namespace expcap::caricature {
namespace {

using landmarks::Affine2d;
using landmarks::Part;
using landmarks::Shape;
using Vec = Eigen::Vector2d;

cv::Mat ToCvAffine(const Affine2d& a) {
  cv::Mat m(2, 3, CV_64F);
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) m.at<double>(r, c) = a(r, c);
  }
  return m;
}

// The layer's mask resampled into a raster whose pixels are `frame_from_raster` of the layer's
// shape frame (binary).
cv::Mat Rasterise(const HairLayer& layer, const Affine2d& frame_from_raster, cv::Size size) {
  const Affine2d mask_from_raster = landmarks::Compose(landmarks::Inverse(layer.shape_from_mask), frame_from_raster);
  cv::Mat out;
  cv::warpAffine(layer.mask, out, ToCvAffine(mask_from_raster), size, cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_CONSTANT, cv::Scalar(0));
  return out > 127;
}

double IoU(const cv::Mat& a, const cv::Mat& b) {
  const double inter = cv::countNonZero(a & b), uni = cv::countNonZero(a | b);
  return uni > 0 ? inter / uni : 1.0;
}

// A generated person on a pale teal background, a colour no generated hair or skin has (the
// generator's own backgrounds are often as dark and grey as the hair, which no colour rule can
// separate next to the head).
samples::Person DistinctBackgroundPerson(int id, uint64_t seed) {
  samples::Person p = samples::MakePerson(id, seed);
  p.look.background_a = {225, 215, 150};
  p.look.background_b = {205, 225, 170};
  return p;
}

struct Portrait {
  cv::Mat frame;      // 512 x 512, neutral, IOD 110 px, light sensor noise
  Shape truth;        // its 59 points
  cv::Mat true_hair;  // where the generator drew hair (binary)
};

Portrait Render(const samples::Person& person) {
  samples::ClipOptions co;
  co.expression = samples::Expression::kNeutral;
  co.frames = 1;
  co.width = co.height = 512;
  co.iod_px = 110;
  co.noise_sigma = 2;
  const samples::ClipGenerator clip(person, co);
  Portrait p;
  p.frame = clip.RenderFrame(0, &p.truth);
  p.true_hair = clip.RenderHairMask(0) > 127;
  return p;
}

// Ten generated people (black, brown, blond, grey hair; light to dark skin), extracted with the
// colour model. Hair of skin's own colour and brightness is not separable (person 6 here: hair
// luma 82 on skin 117 with the skin's chroma): the test asks for most, not all, and a high median.
TEST(ExtractHair, ColourModelMatchesTheGeneratedHairRegion) {
  HairOptions options;
  options.rule = HairRule::kGrabCut;
  std::vector<double> ious;
  for (int id = 0; id < 10; ++id) {
    const samples::Person person = DistinctBackgroundPerson(id, 100 + static_cast<uint64_t>(id));
    const Portrait portrait = Render(person);
    const cv::Mat& frame = portrait.frame;
    const Shape& truth = portrait.truth;
    const cv::Mat& true_hair = portrait.true_hair;
    ASSERT_GT(cv::countNonZero(true_hair), 2000) << "person " << id;
    const HairLayer hair = ExtractHair(frame, truth, options);
    const cv::Mat found = Rasterise(hair, landmarks::IdentityAffine(), frame.size());
    ious.push_back(IoU(found, true_hair));
    std::printf("person %d: hair IoU %.3f\n", id, ious.back());
  }
  std::vector<double> sorted = ious;
  std::sort(sorted.begin(), sorted.end());
  const double median = 0.5 * (sorted[4] + sorted[5]);
  const auto good = std::count_if(ious.begin(), ious.end(), [](double v) { return v > 0.7; });
  std::printf("hair IoU over 10 generated faces: median %.3f, %d above 0.7\n", median, static_cast<int>(good));
  EXPECT_GT(median, 0.85);
  EXPECT_GE(good, 8);
}

// The default rule (dark, non-skin, on the face rim) on generated people whose hair is darker than
// their skin (luma below 0.6 of the skin's): black and dark-brown hair on light to medium skin.
TEST(ExtractHair, DarkHairMatchesTheGeneratedHairRegion) {
  const cv::Vec3b darks[] = {{28, 28, 32}, {35, 50, 70}, {30, 40, 55}};
  std::vector<double> ious;
  for (int id = 0; id < 6; ++id) {
    samples::Person person = DistinctBackgroundPerson(id, 200 + static_cast<uint64_t>(id));
    person.look.hair = darks[id % 3];
    person.look.skin = {static_cast<uint8_t>(140 + 10 * id), static_cast<uint8_t>(165 + 8 * id), static_cast<uint8_t>(205 + 6 * id)};
    const Portrait portrait = Render(person);
    const cv::Mat& frame = portrait.frame;
    const Shape& truth = portrait.truth;
    const cv::Mat& true_hair = portrait.true_hair;
    const HairLayer hair = ExtractHair(frame, truth);
    ious.push_back(IoU(Rasterise(hair, landmarks::IdentityAffine(), frame.size()), true_hair));
    std::printf("person %d (dark hair): IoU %.3f\n", id, ious.back());
    EXPECT_GT(ious.back(), 0.8) << "person " << id;
  }
}

// The generator's own people on their own backgrounds (mid-tone colours mixed with soft shapes,
// often as dark as the hair), every hair colour it has (black, brown, blond, auburn, grey): the
// default rule against the generator's hair region. EXPCAP_HAIR_DUMP=DIR writes each frame with
// the found (red) and true (green) outlines.
TEST(ExtractHair, GeneratedPeopleOnTheirOwnBackgrounds) {
  std::vector<double> ious;
  for (int id = 0; id < 20; ++id) {
    const samples::Person person = samples::MakePerson(id, 300 + static_cast<uint64_t>(id));
    const Portrait portrait = Render(person);
    const HairLayer hair = ExtractHair(portrait.frame, portrait.truth);
    const cv::Mat found = Rasterise(hair, landmarks::IdentityAffine(), portrait.frame.size());
    ious.push_back(IoU(found, portrait.true_hair));
    std::printf("person %2d (hair %3d %3d %3d, background %3d %3d %3d): IoU %.3f\n", id,
                person.look.hair[0], person.look.hair[1], person.look.hair[2],
                person.look.background_a[0], person.look.background_a[1],
                person.look.background_a[2], ious.back());
    if (const char* dump = std::getenv("EXPCAP_HAIR_DUMP")) {
      cv::Mat view = portrait.frame.clone();
      std::vector<std::vector<cv::Point>> c;
      cv::findContours(found.clone(), c, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
      cv::drawContours(view, c, -1, cv::Scalar(0, 0, 255), 2);
      c.clear();
      cv::findContours(portrait.true_hair.clone(), c, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
      cv::drawContours(view, c, -1, cv::Scalar(0, 255, 0), 1);
      cv::imwrite(std::string(dump) + "/p" + std::to_string(id) + ".png", view);
    }
  }
  std::vector<double> sorted = ious;
  std::sort(sorted.begin(), sorted.end());
  const auto good = std::count_if(ious.begin(), ious.end(), [](double v) { return v > 0.7; });
  const double median = 0.5 * (sorted[9] + sorted[10]);
  std::printf("hair IoU over 20 generated people on their own backgrounds: median %.3f, min %.3f, %d above 0.7\n",
              median, sorted[0], static_cast<int>(good));
  // Measured 0.92 / 0.80 (session 5's rule learning the hair on the rim alone: 0.91 / 0.85; the
  // darkness rule: 0.10, 2 of 20 above 0.7).
  EXPECT_GT(median, 0.85);
  EXPECT_GT(sorted[0], 0.75);
  EXPECT_EQ(good, 20);
}

// A high forehead: the hairline 1.15-1.25 IOD above the eyes (the generator's own 0.72-0.92), so
// the forehead's skin lies between the face outline's rim and the hair. The hair is found above
// it, not only where the rim reaches it beside the temples.
TEST(ExtractHair, HairAboveAHighForeheadIsFound) {
  std::vector<double> ious;
  for (int id = 0; id < 8; ++id) {
    samples::Person person = samples::MakePerson(id, 500 + static_cast<uint64_t>(id));
    person.look.forehead_height = 1.15 + 0.1 * (id % 2);
    const Portrait portrait = Render(person);
    const HairLayer hair = ExtractHair(portrait.frame, portrait.truth);
    ious.push_back(IoU(Rasterise(hair, landmarks::IdentityAffine(), portrait.frame.size()), portrait.true_hair));
    std::printf("person %d (forehead %.2f IOD): hair IoU %.3f\n", id, person.look.forehead_height, ious.back());
  }
  std::sort(ious.begin(), ious.end());
  std::printf("high foreheads: median IoU %.3f, min %.3f\n", 0.5 * (ious[3] + ious[4]), ious[0]);
  // Measured 0.90 / 0.86 (learning the hair on the rim alone: 0.90 / 0.73).
  EXPECT_GT(0.5 * (ious[3] + ious[4]), 0.85);
  EXPECT_GT(ious[0], 0.8);
}

TEST(ExtractHair, RefusesBadInput) {
  const cv::Mat frame(200, 200, CV_8UC3, cv::Scalar(200, 200, 200));
  Shape s = samples::MeanNeutralShape() * 40.0;
  for (auto& p : s.points) p += Vec(100, 90);
  EXPECT_NO_THROW(ExtractHair(frame, s));
  Shape missing = s;
  missing[landmarks::PartPoints(Part::kJaw)[3]] = Vec(NAN, NAN);
  EXPECT_THROW(ExtractHair(frame, missing), Error);
  EXPECT_THROW(ExtractHair(cv::Mat(), s), Error);
  EXPECT_THROW(ExtractHair(cv::Mat(10, 10, CV_8UC1), s), Error);
  EXPECT_THROW(ExtractHair(frame, s * 0.1), Error);  // IOD of 4 px
  HairOptions bad;
  bad.dark_fraction = -1;
  EXPECT_THROW(ExtractHair(frame, s, bad), Error);
}

HairLayer Blob() {
  HairLayer h;
  h.mask = cv::Mat(120, 160, CV_8U, cv::Scalar(0));
  cv::ellipse(h.mask, {80, 60}, {60, 35}, 0, 0, 360, cv::Scalar(255), cv::FILLED);
  cv::rectangle(h.mask, {20, 55}, {40, 110}, cv::Scalar(255), cv::FILLED);
  h.shape_from_mask << 1.5, 0, -120, 0, 1.5, -190;  // above the face of MeanNeutralShape() * 100
  return h;
}

TEST(WarpHair, SameFaceIsTheIdentity) {
  const Shape face = samples::MeanNeutralShape() * 100.0;
  const HairLayer h = Blob();
  const HairLayer w = WarpHair(h, face, face);
  const Affine2d frame_from_raster = h.shape_from_mask;
  EXPECT_GT(IoU(Rasterise(w, frame_from_raster, h.mask.size()), h.mask > 127), 0.98);
}

TEST(WarpHair, AnAffineChangeOfTheFaceMovesTheHairByTheSameAffineMap) {
  const Shape face = samples::MeanNeutralShape() * 100.0;
  const double a = 0.35;
  Affine2d t;
  t << 1.6 * std::cos(a), -1.6 * std::sin(a), 300, 1.6 * std::sin(a) * 1.1, 1.6 * std::cos(a), -50;
  const Shape moved = landmarks::Apply(t, face);
  const HairLayer h = Blob();
  const HairLayer w = WarpHair(h, face, moved);
  // Expected: the source mask under t, rasterised in the source raster mapped by t.
  const Affine2d raster = landmarks::Compose(t, h.shape_from_mask);
  EXPECT_GT(IoU(Rasterise(w, raster, h.mask.size()), h.mask > 127), 0.97);
  // Resolution carried over: pixels per face size stay about the same.
  EXPECT_NEAR(std::sqrt(std::abs(w.shape_from_mask.leftCols<2>().determinant())),
              1.5 * std::sqrt(std::abs(t.leftCols<2>().determinant())), 0.2);
}

TEST(WarpHair, ControlPointsLandOnTheCaricaturesPoints) {
  const Shape face = samples::MeanNeutralShape() * 100.0;
  // Small discs at the jaw and brow points.
  HairLayer h;
  h.mask = cv::Mat(400, 400, CV_8U, cv::Scalar(0));
  h.shape_from_mask << 1, 0, -200, 0, 1, -150;
  const Affine2d mask_from_shape = landmarks::Inverse(h.shape_from_mask);
  std::vector<int> idx;
  for (Part p : {Part::kJaw, Part::kBrowLeft, Part::kBrowRight}) {
    for (int i : landmarks::PartPoints(p)) idx.push_back(i);
  }
  for (int i : idx) {
    const Vec m = landmarks::Apply(mask_from_shape, face[i]);
    cv::circle(h.mask, cv::Point(static_cast<int>(std::lround(m.x())), static_cast<int>(std::lround(m.y()))), 3,
               cv::Scalar(255), cv::FILLED);
  }
  // A caricature: wider jaw, brows raised (not an affine change).
  Shape car = face;
  for (int i : landmarks::PartPoints(Part::kJaw)) car[i].x() *= 1.25;
  for (Part p : {Part::kBrowLeft, Part::kBrowRight}) {
    for (int i : landmarks::PartPoints(p)) car[i].y() -= 18;
  }
  const HairLayer w = WarpHair(h, face, car);
  const Affine2d mask_from_car = landmarks::Inverse(w.shape_from_mask);
  for (int i : idx) {
    const Vec m = landmarks::Apply(mask_from_car, car[i]);
    const cv::Point px(static_cast<int>(std::lround(m.x())), static_cast<int>(std::lround(m.y())));
    ASSERT_TRUE(cv::Rect(0, 0, w.mask.cols, w.mask.rows).contains(px)) << i;
    EXPECT_EQ(w.mask.at<uint8_t>(px), 255) << "point " << i;
    // And not where the point was before, when it moved by more than the disc.
    const Vec old = landmarks::Apply(mask_from_car, face[i]);
    if ((car[i] - face[i]).norm() > 10) {
      const cv::Point po(static_cast<int>(std::lround(old.x())), static_cast<int>(std::lround(old.y())));
      if (cv::Rect(0, 0, w.mask.cols, w.mask.rows).contains(po)) {
        EXPECT_EQ(w.mask.at<uint8_t>(po), 0) << i;
      }
    }
  }
}

TEST(WarpHair, RefusesMissingOrDegenerateControlPoints) {
  const Shape face = samples::MeanNeutralShape() * 100.0;
  Shape bad = face;
  bad[landmarks::PartPoints(Part::kBrowLeft)[0]] = Vec(NAN, 0);
  EXPECT_THROW(WarpHair(Blob(), face, bad), Error);
  Shape line = face;
  for (auto& p : line.points) p.y() = 0;  // all on one line
  EXPECT_THROW(WarpHair(Blob(), face, line), Error);
  HairLayer empty;
  EXPECT_THROW(WarpHair(empty, face, face), Error);
}

}  // namespace
}  // namespace expcap::caricature
