// Face drawings: strokes lie on the curves through the points (dark pixels near every point, none
// far from the part contours), closed parts closed and open parts open, the page transform fits
// with the margin or is taken as given, hair fills under the lines, the side image sits left; SVG
// is well-formed with one stroked path per part, PDF is a PDF, PNG decodes at the asked size.
#include "expcap/viz/face_drawing.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "expcap/base/error.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"
#include "xml_check.h"

namespace expcap::viz {
namespace {

using ::testing::HasSubstr;
using expcap::testing::TempDir;
using landmarks::kAllParts;
using landmarks::Part;
using landmarks::PartPoints;
using landmarks::Shape;
using Vec = Eigen::Vector2d;

// Each part on its own arc (radius 60, over 300 degrees) in a cell of a 3 x 3 grid of 200 px
// cells: the chord from its last point back to its first is far from everything else.
Shape ArcShape() {
  Shape s;
  int cell = 0;
  for (Part p : kAllParts) {
    const auto idx = PartPoints(p);
    const double cx = 100 + 200 * (cell % 3), cy = 100 + 200 * (cell / 3);
    for (size_t k = 0; k < idx.size(); ++k) {
      const double a = (300.0 * static_cast<double>(k) / static_cast<double>(idx.size() - 1)) * M_PI / 180.0;
      s[idx[k]] = {cx + 60 * std::cos(a), cy + 60 * std::sin(a)};
    }
    ++cell;
  }
  return s;
}

landmarks::Affine2d Identity() { return landmarks::IdentityAffine(); }

FaceDrawingOptions Page(int size) {
  FaceDrawingOptions o;
  o.width_px = o.height_px = size;
  return o;
}

FaceDrawingExtras WithTransform(const landmarks::Affine2d& t) {
  FaceDrawingExtras e;
  e.page_from_shape = t;
  return e;
}

bool Dark(const cv::Vec3b& px) { return px[0] < 128 && px[1] < 128 && px[2] < 128; }

cv::Mat DarkMask(const cv::Mat& bgr) {
  cv::Mat grey, dark;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  cv::threshold(grey, dark, 127, 255, cv::THRESH_BINARY_INV);
  return dark;
}

// Distance (px) from p to the nearest dark pixel.
double DistanceToDark(const cv::Mat& dark, const Vec& p) {
  double best = 1e9;
  for (int y = 0; y < dark.rows; ++y) {
    for (int x = 0; x < dark.cols; ++x) {
      if (dark.at<uint8_t>(y, x)) best = std::min(best, std::hypot(x - p.x(), y - p.y()));
    }
  }
  return best;
}

TEST(FaceDrawing, StrokesPassThroughEveryPointAndNowhereFarFromTheContours) {
  const Shape s = samples::MeanNeutralShape() * 100.0;  // IOD 100, eye midpoint at the origin
  FaceDrawingOptions o;
  o.width_px = o.height_px = 400;
  const landmarks::Affine2d t = FitPageFromShape(s, o);
  const cv::Mat img = RenderFaceDrawing(s, o, WithTransform(t));
  ASSERT_EQ(img.type(), CV_8UC3);
  ASSERT_EQ(img.cols, 400);
  ASSERT_EQ(img.rows, 400);
  const cv::Mat dark = DarkMask(img);
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    const Vec p = landmarks::Apply(t, s[i]);
    EXPECT_LT(DistanceToDark(dark, p), 1.0) << "point " << i << " at " << p.transpose();
  }
  // Every dark pixel lies near the polyline through some part's points (the smooth curve bends
  // away from the chords by a few pixels only): distance transform of the polylines.
  cv::Mat lines(img.size(), CV_8U, cv::Scalar(255));
  for (Part part : kAllParts) {
    const auto idx = PartPoints(part);
    std::vector<cv::Point> pts;
    for (int i : idx) {
      const Vec p = landmarks::Apply(t, s[i]);
      pts.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
    }
    cv::polylines(lines, pts, landmarks::PartIsClosed(part), cv::Scalar(0), 1);
  }
  cv::Mat dist;
  cv::distanceTransform(lines, dist, cv::DIST_L2, 3);
  const double iod_page = 100.0 * t(0, 0);
  const double stroke = 0.025 * iod_page;
  int far = 0, total = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      if (!dark.at<uint8_t>(y, x)) continue;
      ++total;
      if (dist.at<float>(y, x) > stroke / 2 + 0.03 * iod_page) ++far;
    }
  }
  EXPECT_GT(total, 2000);
  EXPECT_EQ(far, 0) << "of " << total << " dark pixels";
  // The margin: nothing dark within 0.08 * 400 - stroke of the border.
  const int m = static_cast<int>(0.08 * 400 - stroke);
  const cv::Rect inner(m, m, 400 - 2 * m, 400 - 2 * m);
  EXPECT_EQ(cv::countNonZero(dark) - cv::countNonZero(dark(inner)), 0);
}

TEST(FaceDrawing, ClosedPartsAreClosedOpenPartsOpen) {
  const Shape s = ArcShape();
  FaceDrawingOptions o;
  o.width_px = o.height_px = 600;
  o.sharp_corners = false;
  o.nose_bridge = false;
  const cv::Mat img = RenderFaceDrawing(s, o, WithTransform(Identity()));
  const cv::Mat dark = DarkMask(img);
  for (Part part : kAllParts) {
    const auto idx = PartPoints(part);
    if (part == Part::kNose) continue;  // without the bridge its first points are not drawn
    // The middle of the 60-degree gap of the arc: on the closing curve only.
    const Vec first = s[idx.front()], last = s[idx.back()];
    const Vec mid = (first + last) / 2;
    const Vec centre = (first + s[idx[idx.size() / 2]]) / 2;  // only approximately the centre
    (void)centre;
    const double d = DistanceToDark(dark, mid);
    if (landmarks::PartIsClosed(part)) {
      EXPECT_LT(d, 12.0) << landmarks::PartName(part);
    } else {
      EXPECT_GT(d, 20.0) << landmarks::PartName(part);
    }
  }
}

TEST(FaceDrawing, SameTransformSamePixelsAndFitCentresTheFace) {
  const Shape s = samples::MeanNeutralShape() * 50.0 + Shape::Zero();
  FaceDrawingOptions o;
  const landmarks::Affine2d t = FitPageFromShape(s, o);
  EXPECT_NEAR(t(0, 1), 0.0, 1e-12);
  EXPECT_NEAR(t(0, 0), t(1, 1), 1e-12);
  // A moved copy drawn with the same transform moves on the page by the same amount (scaled).
  Shape moved = s;
  for (auto& p : moved.points) p += Vec(2.0, 0.0);
  const cv::Mat a = RenderFaceDrawing(s, o, WithTransform(t));
  const cv::Mat b = RenderFaceDrawing(moved, o, WithTransform(t));
  const cv::Mat refit = RenderFaceDrawing(moved, o);  // fitted anew: the same picture as a
  cv::Mat diff;
  cv::absdiff(a, refit, diff);
  EXPECT_LE(cv::norm(diff, cv::NORM_INF), 2.0);
  // Ink-weighted centroids (antialiased edges count by their coverage).
  auto ink = [](const cv::Mat& bgr) {
    cv::Mat grey;
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    return cv::moments(255 - grey, false);
  };
  const cv::Moments ma = ink(a), mb = ink(b);
  EXPECT_NEAR(mb.m10 / mb.m00 - ma.m10 / ma.m00, 2.0 * t(0, 0), 0.1);
  EXPECT_NEAR(mb.m01 / mb.m00, ma.m01 / ma.m00, 0.1);
  // The fitted face is centred on the page.
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (const auto& p : s.points) {
    const Vec q = landmarks::Apply(t, p);
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  EXPECT_NEAR((lo + hi).x() / 2, o.width_px / 2.0, 1e-9);
  EXPECT_NEAR((lo + hi).y() / 2, o.height_px / 2.0, 1e-9);
  EXPECT_NEAR(std::max(hi.x() - lo.x(), hi.y() - lo.y()), o.width_px * (1 - 2 * o.margin), 1e-6);
}

TEST(FaceDrawing, MissingPointsBreakTheirCurvesOnly) {
  Shape s = ArcShape();
  const auto mouth = PartPoints(Part::kMouth);
  s[mouth[3]] = Vec(NAN, NAN);
  const cv::Mat img = RenderFaceDrawing(s, Page(600), WithTransform(Identity()));
  const cv::Mat dark = DarkMask(img);
  EXPECT_GT(DistanceToDark(dark, (s[mouth[2]] + s[mouth[4]]) / 2), 6.0);  // the gap
  EXPECT_LT(DistanceToDark(dark, s[mouth[6]]), 1.0);                        // the rest is drawn
  Shape empty;
  EXPECT_THROW(RenderFaceDrawing(empty, {}), Error);
}

TEST(FaceDrawing, HairFillsUnderTheLinesWhereTheMaskSays) {
  const Shape s = samples::MeanNeutralShape() * 100.0;
  // Mask pixels of 2 shape units; a disc above the brows.
  MaskLayer hair;
  hair.mask = cv::Mat(100, 100, CV_8U, cv::Scalar(0));
  cv::circle(hair.mask, {50, 50}, 30, cv::Scalar(255), cv::FILLED);
  hair.shape_from_mask << 2, 0, -100, 0, 2, -230;  // disc centre at (0, -130), radius 60
  FaceDrawingOptions o;
  const landmarks::Affine2d t = FitPageFromShape(s, o, hair);
  FaceDrawingExtras extras = WithTransform(t);
  extras.hair = hair;
  const cv::Mat img = RenderFaceDrawing(s, o, extras);
  auto page = [&](double x, double y) {
    const Vec p = landmarks::Apply(t, Vec(x, y));
    return img.at<cv::Vec3b>(static_cast<int>(std::lround(p.y())), static_cast<int>(std::lround(p.x())));
  };
  EXPECT_TRUE(Dark(page(0, -130)));
  EXPECT_TRUE(Dark(page(45, -130)));
  EXPECT_FALSE(Dark(page(70, -130)));
  EXPECT_FALSE(Dark(page(0, -130 - 68)));
  // The fit took the hair in: its top is inside the page, below the margin.
  const Vec top = landmarks::Apply(t, Vec(0, -190));
  EXPECT_NEAR(top.y(), o.margin * o.height_px, 3.0);
  extras.hair = MaskLayer{};
  EXPECT_THROW(RenderFaceDrawing(s, o, extras), Error);
}

TEST(FaceDrawing, SideImageSitsLeftScaledToThePageHeight) {
  const Shape s = samples::MeanNeutralShape() * 100.0;
  cv::Mat photo(100, 80, CV_8UC3, cv::Scalar(0, 200, 0));
  FaceDrawingOptions o;
  o.width_px = 300;
  o.height_px = 200;
  FaceDrawingExtras extras;
  extras.side_image_bgr = photo;
  const cv::Mat img = RenderFaceDrawing(s, o, extras);
  ASSERT_EQ(img.rows, 200);
  ASSERT_EQ(img.cols, 160 + 300);
  const cv::Vec3b in_photo = img.at<cv::Vec3b>(100, 80);
  EXPECT_NEAR(in_photo[1], 200, 2);
  EXPECT_NEAR(in_photo[0], 0, 2);
  // No green in the drawing's part; the drawing is there.
  int green = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 160; x < img.cols; ++x) green += img.at<cv::Vec3b>(y, x)[1] > img.at<cv::Vec3b>(y, x)[2] + 50;
  }
  EXPECT_EQ(green, 0);
  EXPECT_GT(cv::countNonZero(DarkMask(img(cv::Rect(160, 0, 300, 200)))), 500);
}

TEST(FaceDrawing, SvgHasOnePathPerPartPdfIsPdfPngHasTheSize) {
  TempDir dir;
  const Shape s = samples::MeanNeutralShape() * 100.0;
  FaceDrawingOptions o;
  o.width_px = 640;
  o.height_px = 480;
  WriteFaceDrawing(s, o, dir / "face.svg");
  std::ifstream in(dir / "face.svg");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string svg = ss.str();
  std::string why;
  EXPECT_TRUE(testing::WellFormedXml(svg, &why)) << why;
  int stroked = 0;
  std::vector<int> subpaths;
  for (const testing::SvgPath& p : testing::SvgPaths(svg)) {
    if (!p.stroke) continue;
    ++stroked;
    subpaths.push_back(p.subpaths);
  }
  // 7 parts, the nose as bridge + base (two stroke widths): 8 stroked paths, one sub-path each.
  EXPECT_EQ(stroked, landmarks::kNumParts + 1);
  for (int n : subpaths) EXPECT_EQ(n, 1);
  o.nose_bridge = false;
  WriteFaceDrawing(s, o, dir / "face.pdf");
  std::ifstream pdf(dir / "face.pdf", std::ios::binary);
  std::string head(5, '\0');
  pdf.read(head.data(), 5);
  EXPECT_EQ(head, "%PDF-");
  WriteFaceDrawing(s, o, dir / "face.PNG");
  const cv::Mat back = cv::imread((dir / "face.PNG").string());
  ASSERT_FALSE(back.empty());
  EXPECT_EQ(back.cols, 640);
  EXPECT_EQ(back.rows, 480);
  EXPECT_THROW(WriteFaceDrawing(s, o, dir / "face.jpg"), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "face.jpg"));
  FaceDrawingOptions bad;
  bad.margin = 0.5;
  EXPECT_THROW(bad.Check(), Error);
  bad = {};
  bad.width_px = 4;
  EXPECT_THROW(RenderFaceDrawing(s, bad), Error);
}

TEST(ContactSheet, FramesInAGridWithLabels) {
  std::vector<cv::Mat> frames;
  std::vector<std::string> labels;
  for (int k = 0; k < 5; ++k) {
    frames.emplace_back(100, 100, CV_8UC3, cv::Scalar(40 * k, 0, 255 - 40 * k));
    labels.push_back("k=" + std::to_string(k));
  }
  ContactSheetOptions o;
  o.columns = 3;
  o.cell_width_px = 100;
  o.gap_px = 10;
  const cv::Mat sheet = RenderContactSheet(frames, labels, o);
  EXPECT_EQ(sheet.cols, 10 + 3 * 110);
  EXPECT_EQ(sheet.rows, 10 + 2 * (100 + 28 + 10));
  // Frame 4 is in row 1, column 1; its centre has its colour.
  const cv::Vec3b c = sheet.at<cv::Vec3b>(10 + 138 + 50, 10 + 110 + 50);
  EXPECT_NEAR(c[0], 160, 2);
  EXPECT_NEAR(c[2], 95, 2);
  // Labels: dark pixels under each frame of the first row.
  const cv::Mat dark = DarkMask(sheet(cv::Rect(10, 112, 100, 24)));
  EXPECT_GT(cv::countNonZero(dark), 20);
  TempDir dir;
  WriteContactSheet(frames, labels, dir / "sheet.pdf", o);
  EXPECT_GT(std::filesystem::file_size(dir / "sheet.pdf"), 500u);
  EXPECT_THROW(RenderContactSheet(frames, {"one"}, o), Error);
  EXPECT_THROW(RenderContactSheet({}, {}, o), Error);
}

TEST(ContactSheet, LongLabelsAndTitleAreDrawnSmallerToFitTheirRoom) {
  // A label far wider than its cell, next to a cell without one, and a title far wider than the
  // sheet: the label stays within its cell and half the gap either side, the title on the page.
  std::vector<cv::Mat> frames(3, cv::Mat(100, 100, CV_8UC3, cv::Scalar(255, 255, 255)));
  const std::vector<std::string> labels = {"", "a label much, much longer than the cell it belongs to", ""};
  ContactSheetOptions o;
  o.columns = 3;
  o.cell_width_px = 100;
  o.gap_px = 10;
  o.title = "a title that is much too long for a sheet of three small cells, so it must shrink to fit";
  const cv::Mat sheet = RenderContactSheet(frames, labels, o);
  const int label_top = static_cast<int>(10 + 2.6 * o.label_px) + 100 + 1;
  const cv::Mat band = DarkMask(sheet(cv::Rect(0, label_top, sheet.cols, sheet.rows - label_top)));
  std::vector<cv::Point> dark;
  cv::findNonZero(band, dark);
  ASSERT_FALSE(dark.empty());
  for (const auto& p : dark) {
    EXPECT_GE(p.x, 10 + 110 - 5) << "label runs into the cell on its left";
    EXPECT_LE(p.x, 10 + 110 + 100 + 5) << "label runs into the cell on its right";
  }
  const cv::Mat title = DarkMask(sheet(cv::Rect(0, 0, sheet.cols, 10 + static_cast<int>(2.6 * o.label_px))));
  std::vector<cv::Point> t;
  cv::findNonZero(title, t);
  ASSERT_FALSE(t.empty());
  for (const auto& p : t) {
    EXPECT_GE(p.x, 8) << "title cut at the left";
    EXPECT_LE(p.x, sheet.cols - 9) << "title cut at the right";
  }
}

}  // namespace
}  // namespace expcap::viz
