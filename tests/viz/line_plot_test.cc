// Line plots: the PNG has its size, lines where the data says and background elsewhere; the SVG is
// well-formed XML carrying the series.
#include "expcap/viz/line_plot.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "expcap/base/error.h"
#include "test_support.h"
#include "xml_check.h"

namespace expcap::viz {
namespace {

using ::testing::HasSubstr;
using expcap::testing::TempDir;
using expcap::viz::testing::SameColour;
using expcap::viz::testing::SvgPath;
using expcap::viz::testing::SvgPaths;
using expcap::viz::testing::WellFormedXml;

bool IsColour(const cv::Vec3b& px, Colour c, int tol = 12) {
  return std::abs(px[0] - c.b) <= tol && std::abs(px[1] - c.g) <= tol && std::abs(px[2] - c.r) <= tol;
}

bool IsWhite(const cv::Vec3b& px) { return px[0] == 255 && px[1] == 255 && px[2] == 255; }

// Rows of column `col` whose pixel has colour c.
std::vector<int> RowsWithColour(const cv::Mat& img, int col, Colour c) {
  std::vector<int> rows;
  for (int y = 0; y < img.rows; ++y) {
    if (IsColour(img.at<cv::Vec3b>(y, col), c)) rows.push_back(y);
  }
  return rows;
}

double MeanOf(const std::vector<int>& v) {
  double s = 0;
  for (int x : v) s += x;
  return v.empty() ? NAN : s / static_cast<double>(v.size());
}

Series Constant(const std::string& label, double y, Colour c) {
  Series s;
  s.label = label;
  s.colour = c;
  s.line_width = 2;
  for (int i = 0; i <= 100; ++i) {
    s.x.push_back(i * 0.1);
    s.y.push_back(y);
  }
  return s;
}

constexpr Colour kRed{230, 0, 0}, kGreen{0, 170, 0}, kBlue{0, 0, 230};

TEST(LinePlot, PngLinesAreWhereTheDataIsAndBackgroundElsewhere) {
  LinePlot plot;
  plot.title = "three levels";
  plot.x_title = "time (s)";
  Panel p;
  p.y_title = "value (px)";
  p.y_min = 0;
  p.y_max = 4;
  p.series = {Constant("one", 1.0, kRed), Constant("two", 2.0, kGreen), Constant("three", 3.0, kBlue)};
  plot.panels.push_back(p);
  LinePlotOptions o;
  o.width = 800;
  o.panel_height = 300;
  const cv::Mat img = RenderLinePlotPng(plot, o);
  ASSERT_EQ(img.type(), CV_8UC3);
  EXPECT_EQ(img.cols, 800);
  EXPECT_GT(img.rows, 300);
  EXPECT_LT(img.rows, 300 + 250);

  // A column in the left third, away from the legend (top right).
  const int col = img.cols / 3;
  const double r1 = MeanOf(RowsWithColour(img, col, kRed));
  const double r2 = MeanOf(RowsWithColour(img, col, kGreen));
  const double r3 = MeanOf(RowsWithColour(img, col, kBlue));
  ASSERT_FALSE(std::isnan(r1) || std::isnan(r2) || std::isnan(r3));
  // Higher values higher up, equally spaced (linear axis), each line a few pixels thick.
  EXPECT_GT(r1, r2);
  EXPECT_GT(r2, r3);
  EXPECT_NEAR(r1 - r2, r2 - r3, 1.5);
  EXPECT_NEAR(r1 - r2, 300.0 / 4.0, 2.0);  // 1 unit = panel height / 4 (range fixed to 0..4)
  EXPECT_LE(RowsWithColour(img, col, kRed).size(), 5u);
  // The same rows all across the plot (constant series), and nowhere else in that column.
  for (int c = img.cols / 5; c < img.cols / 2; c += 37) {
    EXPECT_NEAR(MeanOf(RowsWithColour(img, c, kGreen)), r2, 1.0) << "column " << c;
  }
  // Between the lines: background (white) at mid-height between levels one and two, except
  // possibly grid lines, which are light grey, never a series colour.
  const int between = static_cast<int>(std::lround((r1 + r2) / 2 + 9));
  int white = 0, total = 0;
  for (int c = img.cols / 5; c < img.cols / 2; ++c) {
    ++total;
    if (IsWhite(img.at<cv::Vec3b>(between, c))) ++white;
  }
  EXPECT_GT(white, total * 9 / 10);
  // The margins outside the plot area carry no series colour.
  for (int y = 0; y < img.rows; ++y) {
    EXPECT_FALSE(IsColour(img.at<cv::Vec3b>(y, 3), kGreen));
  }
}

TEST(LinePlot, BandThresholdAndStackedPanels) {
  LinePlot plot;
  plot.title = "bands";
  plot.x_title = "frame";
  Panel top;
  top.y_title = "error (% of IOD)";
  top.y_min = 0;
  top.y_max = 20;
  top.threshold = 10;
  top.threshold_label = "10 %";
  Series s = Constant("mean", 5.0, kBlue);
  s.band_low.assign(s.x.size(), 3.0);
  s.band_high.assign(s.x.size(), 7.0);
  top.series.push_back(s);
  Panel bottom;
  bottom.y_title = "other";
  bottom.series.push_back(Constant("flat", 1.0, kGreen));
  plot.panels = {top, bottom};
  LinePlotOptions o;
  o.width = 700;
  o.panel_height = 200;
  const cv::Mat img = RenderLinePlotPng(plot, o);
  EXPECT_EQ(img.cols, 700);
  EXPECT_GT(img.rows, 2 * 200);
  const int col = img.cols / 4;
  const double mean_row = MeanOf(RowsWithColour(img, col, kBlue));
  ASSERT_FALSE(std::isnan(mean_row));
  // 1 unit = 10 px: the band spans rows mean_row - 20 .. mean_row + 20, tinted blue.
  for (int dy : {-15, -8, 8, 15}) {
    const cv::Vec3b px = img.at<cv::Vec3b>(static_cast<int>(mean_row) + dy, col);
    EXPECT_GT(px[0], px[2] + 20) << "dy " << dy;  // bluish
    EXPECT_FALSE(IsWhite(px));
  }
  const cv::Vec3b outside = img.at<cv::Vec3b>(static_cast<int>(mean_row) + 28, col);
  EXPECT_TRUE(IsWhite(outside) || (outside[0] == outside[1] && outside[1] == outside[2]));
  // The threshold (dashed, red-ish) sits 50 px above the mean line (5 units).
  int threshold_pixels = 0;
  const int threshold_row = static_cast<int>(std::lround(mean_row - 50));
  for (int c = 0; c < img.cols; ++c) {
    for (int dy = -1; dy <= 1; ++dy) {
      const cv::Vec3b px = img.at<cv::Vec3b>(threshold_row + dy, c);
      if (px[2] > 150 && px[1] < 110 && px[0] < 110) ++threshold_pixels;
    }
  }
  EXPECT_GT(threshold_pixels, img.cols / 4);
  // The second panel's series is below the first panel.
  const double flat_row = MeanOf(RowsWithColour(img, col, kGreen));
  EXPECT_GT(flat_row, mean_row + 100);
}

TEST(LinePlot, SpansShadeTheWholeHeightOfTheirXRange) {
  LinePlot plot;
  Panel p;
  p.y_min = 0;
  p.y_max = 10;
  p.series.push_back(Constant("", 1.0, kBlue));  // x from 0 to 10
  XSpans spans;
  spans.label = "lost";
  spans.colour = Colour{255, 0, 0};
  spans.alpha = 0.5;
  spans.ranges = {{2.0, 3.0}, {6.0, 6.5}};
  p.spans.push_back(spans);
  plot.panels.push_back(p);
  LinePlotOptions o;
  o.width = 600;
  o.panel_height = 200;
  const cv::Mat img = RenderLinePlotPng(plot, o);
  // Find the plot area from the blue line: its first and last columns are x = 0 and x = 10.
  int first = -1, last = -1, line_row = -1;
  for (int c = 0; c < img.cols; ++c) {
    const auto rows = RowsWithColour(img, c, kBlue);
    if (rows.empty()) continue;
    if (first < 0) first = c;
    last = c;
    line_row = rows[0];
  }
  ASSERT_GT(last - first, 300);
  auto col_of = [&](double x) { return static_cast<int>(std::lround(first + x / 10.0 * (last - first))); };
  // 5 units above the line (50 % of the height, away from grid and legend): tinted inside the
  // spans (half red over white), white outside.
  const int row = line_row - 4 * (200 / 10) - 7;
  for (double x : {2.2, 2.5, 2.8, 6.25}) {
    const cv::Vec3b px = img.at<cv::Vec3b>(row, col_of(x));
    EXPECT_GT(px[2], 240) << x;
    EXPECT_NEAR(px[1], 128, 12) << x;
    EXPECT_NEAR(px[0], 128, 12) << x;
  }
  for (double x : {1.5, 3.5, 5.5, 7.0}) EXPECT_TRUE(IsWhite(img.at<cv::Vec3b>(row, col_of(x)))) << x;
  // And from top to bottom of the panel.
  EXPECT_FALSE(IsWhite(img.at<cv::Vec3b>(line_row - 15 * 10 - 25, col_of(2.5))));
}

TEST(LinePlot, NonFiniteValuesBreakTheLine) {
  LinePlot plot;
  Panel p;
  p.y_min = 0;
  p.y_max = 2;
  Series s = Constant("gappy", 1.0, kRed);
  for (size_t i = 40; i < 60; ++i) s.y[i] = NAN;
  p.series.push_back(s);
  plot.panels.push_back(p);
  LinePlotOptions o;
  o.width = 600;
  o.panel_height = 200;
  const cv::Mat img = RenderLinePlotPng(plot, o);
  // Columns in the middle of the gap (x = 5.0) have no red; columns at x ~ 2 do.
  int left = 0, gap = 0;
  for (int c = 0; c < img.cols; ++c) {
    const size_t n = RowsWithColour(img, c, kRed).size();
    if (n == 0) continue;
    if (c > img.cols / 2 - 10 && c < img.cols / 2 + 10) ++gap;
    if (c < img.cols / 3) ++left;
  }
  EXPECT_EQ(gap, 0);
  EXPECT_GT(left, 50);
}

TEST(LinePlot, SvgIsWellFormedXmlContainingTheSeries) {
  LinePlot plot;
  plot.title = "error <of> tracker & friends";
  plot.x_title = "time (s)";
  Panel p;
  p.y_title = "error (% of IOD)";
  p.threshold = 10;
  Series a;
  a.label = "alpha & beta";
  for (int i = 0; i < 30; ++i) {
    a.x.push_back(i);
    a.y.push_back(i % 7);
  }
  a.y[10] = NAN;  // two pieces
  Series b = Constant("gamma", 3.0, kBlue);
  // Not collinear: Cairo merges collinear segments of a path into one.
  for (size_t i = 0; i < b.y.size(); ++i) b.y[i] += 0.5 * (i % 2);
  p.series = {a, b};
  plot.panels.push_back(p);
  const std::string svg = RenderLinePlotSvg(plot);
  std::string why;
  EXPECT_TRUE(WellFormedXml(svg, &why)) << why;
  EXPECT_THAT(svg, HasSubstr("<svg xmlns=\"http://www.w3.org/2000/svg\""));
  // One stroked path per unbroken piece: two for alpha (palette colour 0), one of 101 points for
  // gamma (blue); the legend's two-point sample lines do not count.
  const std::vector<SvgPath> paths = SvgPaths(svg);
  const Colour alpha_colour = PaletteColour(0);
  int alpha_pieces = 0, gamma_pieces = 0;
  for (const SvgPath& path : paths) {
    if (!path.stroke || path.points <= 2) continue;
    if (SameColour(*path.stroke, alpha_colour)) ++alpha_pieces;
    if (SameColour(*path.stroke, kBlue)) {
      ++gamma_pieces;
      EXPECT_EQ(path.points, 101);
    }
  }
  EXPECT_EQ(alpha_pieces, 2);
  EXPECT_EQ(gamma_pieces, 1);
  EXPECT_THAT(svg, HasSubstr("stroke-dasharray"));  // the threshold line
  // Text is set as glyph outlines: at least one glyph use per visible character of the titles.
  size_t uses = 0, pos = 0;
  while ((pos = svg.find("xlink:href=\"#glyph", pos)) != std::string::npos) {
    ++uses;
    ++pos;
  }
  const std::string titles = plot.title + plot.x_title + p.y_title;
  EXPECT_GE(uses, static_cast<size_t>(std::count_if(titles.begin(), titles.end(),
                                                    [](char ch) { return ch != ' '; })));
}

TEST(LinePlot, PdfIsAPdfDocument) {
  LinePlot plot;
  Panel p;
  p.series.push_back(Constant("a", 1.0, kRed));
  plot.panels.push_back(p);
  const std::string pdf = RenderLinePlot(plot, "pdf");
  ASSERT_GT(pdf.size(), 200u);
  EXPECT_EQ(pdf.substr(0, 5), "%PDF-");
  EXPECT_NE(pdf.find("%%EOF", pdf.size() - 32), std::string::npos);
  TempDir dir;
  WriteLinePlot(plot, dir / "a.pdf");
  EXPECT_GT(std::filesystem::file_size(dir / "a.pdf"), 200u);
}

// A title too long for the width (compare puts two file names in it) is shrunk and wrapped onto
// more lines; before, it was centred and ran off both sides of the image.
TEST(LinePlot, LongTitleStaysInsideTheImage) {
  LinePlot plot;
  plot.title = "a_rather_long_track_file_name.csv vs another_long_reference_name.json: mean 12.86 %, "
               "p95 15.95 %, 0 of 30 frames failed";
  Panel p;
  p.series.push_back(Constant("a", 1.0, kRed));
  plot.panels.push_back(p);
  LinePlotOptions o;
  o.width = 500;
  const cv::Mat img = RenderLinePlotPng(plot, o);
  LinePlot untitled = plot;
  untitled.title.clear();
  const cv::Mat bare = RenderLinePlotPng(untitled, o);
  // Title rows: everything above the first panel that the untitled plot does not have.
  const int title_rows = img.rows - bare.rows + 20;
  ASSERT_GT(title_rows, 30);
  int dark_rows = 0;
  for (int y = 0; y < title_rows; ++y) {
    bool dark = false;
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b px = img.at<cv::Vec3b>(y, x);
      if (px[0] < 128 && px[1] < 128 && px[2] < 128) {
        dark = true;
        // No text in the outermost 4 columns on either side: nothing was cut off.
        EXPECT_TRUE(x >= 4 && x < img.cols - 4) << "title text at column " << x << ", row " << y;
      }
    }
    dark_rows += dark;
  }
  EXPECT_GT(dark_rows, 15);  // at least two lines of text of about 10 px each
}

TEST(LinePlot, WriteChoosesTheFormatByExtensionAndRefusesOthers) {
  TempDir dir;
  LinePlot plot;
  Panel p;
  p.series.push_back(Constant("a", 1.0, kRed));
  plot.panels.push_back(p);
  WriteLinePlot(plot, dir / "a.png");
  const cv::Mat back = cv::imread((dir / "a.png").string());
  ASSERT_FALSE(back.empty());
  EXPECT_EQ(back.cols, LinePlotOptions{}.width);
  WriteLinePlot(plot, dir / "a.SVG");
  std::ifstream in(dir / "a.SVG");
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_THAT(ss.str(), HasSubstr("<svg"));
  auto error = [](auto fn) {
    try {
      fn();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(error([&] { WriteLinePlot(plot, dir / "a.jpg"); }), HasSubstr("unknown plot file type '.jpg'"));
  EXPECT_FALSE(std::filesystem::exists(dir / "a.jpg"));
  LinePlot empty;
  EXPECT_THAT(error([&] { RenderLinePlotPng(empty); }), HasSubstr("no panel"));
  LinePlot bad = plot;
  bad.panels[0].series[0].y.pop_back();
  EXPECT_THAT(error([&] { RenderLinePlotSvg(bad); }), HasSubstr("101 x values but 100 y values"));
  LinePlot nan = plot;
  for (double& y : nan.panels[0].series[0].y) y = NAN;
  EXPECT_THAT(error([&] { RenderLinePlotPng(nan); }), HasSubstr("no finite data point"));
  LinePlotOptions tiny;
  tiny.width = 10;
  EXPECT_THAT(error([&] { RenderLinePlotPng(plot, tiny); }), HasSubstr("width"));
}

}  // namespace
}  // namespace expcap::viz
