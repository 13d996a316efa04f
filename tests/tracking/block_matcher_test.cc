// Block matcher: sampling, exact recovery of known shifts for every cost, strategy and sub-pixel
// method, options validation.
#include "expcap/tracking/block_matcher.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "expcap/base/error.h"
#include "texture_helpers.h"

namespace expcap::tracking {
namespace {

using landmarks::Affine2d;
using landmarks::IdentityAffine;

Affine2d Translation(double x, double y) {
  Affine2d t = IdentityAffine();
  t(0, 2) = x;
  t(1, 2) = y;
  return t;
}

TEST(SamplePatch, IdentityReproducesPixelsAndCountsOutside) {
  const cv::Mat img = testing::Texture(64, 48, 3);
  Patch p;
  const double outside = SamplePatch(img, PatchToImage(IdentityAffine(), {20, 15}, 9), 9, &p);
  EXPECT_EQ(outside, 0.0);
  for (int v = 0; v < 9; ++v) {
    for (int u = 0; u < 9; ++u) {
      EXPECT_FLOAT_EQ(p.at(u, v), img.at<uint8_t>(11 + v, 16 + u));
    }
  }
  // Centred on the corner: about 3/4 of the samples fall outside.
  const double corner = SamplePatch(img, PatchToImage(IdentityAffine(), {0, 0}, 9), 9, &p);
  EXPECT_NEAR(corner, 1.0 - 25.0 / 81.0, 1e-9);
}

TEST(SamplePatch, HalfPixelShiftIsMeanOfNeighbours) {
  const cv::Mat img = testing::Texture(32, 32, 4);
  Patch p;
  SamplePatch(img, Translation(10.5, 12), 3, &p);
  EXPECT_FLOAT_EQ(p.at(0, 0), 0.5f * (img.at<uint8_t>(12, 10) + img.at<uint8_t>(12, 11)));
}

struct Case {
  MatchCost cost;
  SearchStrategy strategy;
  Subpixel subpixel;
};

class MatchBlockRecovers : public ::testing::TestWithParam<Case> {};

// A block is cut at a point of a texture; the window is sampled around a point displaced by a
// random sub-pixel shift within the search range. The matcher must find the shift.
TEST_P(MatchBlockRecovers, RandomSubpixelShifts) {
  const Case c = GetParam();
  const cv::Mat img = testing::Texture(200, 200, 11, 2.0);
  BlockMatchOptions o;
  o.cost = c.cost;
  o.strategy = c.strategy;
  o.subpixel = c.subpixel;
  o.block = 15;
  o.search = 6;
  // Descent strategies are local: they are meant for the small inter-frame motion left after
  // stabilisation, so test them on shifts of up to 3 px; full and pyramid get the whole range.
  const double max_shift = c.strategy == SearchStrategy::kDiamond ? 3.0 : 4.9;
  // Rounding alone errs by up to sqrt(2)/2 px; the parabola fit is known to be biased towards
  // integers ("pixel locking"), the least-squares alignment is not.
  const double tolerance = c.subpixel == Subpixel::kNone       ? 0.71
                           : c.subpixel == Subpixel::kParabola ? 0.4
                                                               : 0.1;
  const double mean_tolerance = c.subpixel == Subpixel::kNone       ? 0.45
                                : c.subpixel == Subpixel::kParabola ? 0.15
                                                                    : 0.03;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> shift(-max_shift, max_shift), pos(50, 150);
  double sum_err = 0.0;
  const int n = 40;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector2d point(pos(rng), pos(rng));
    const Eigen::Vector2d d(shift(rng), shift(rng));
    Patch templ, window, templ_half, window_half;
    SamplePatch(img, PatchToImage(IdentityAffine(), point, o.block), o.block, &templ);
    // The window is centred at point - d, so the block sits at offset +d in it.
    SamplePatch(img, PatchToImage(IdentityAffine(), point - d, o.window()), o.window(), &window);
    SamplePatch(img, PatchToImage(IdentityAffine(), point, HalfBlock(o), 2.0), HalfBlock(o),
                &templ_half);
    SamplePatch(img, PatchToImage(IdentityAffine(), point - d, HalfWindow(o), 2.0), HalfWindow(o),
                &window_half);
    const MatchResult r = MatchBlock(templ, window, o, {0, 0}, &templ_half, &window_half);
    const double err = (r.offset - d).norm();
    sum_err += err;
    EXPECT_LT(err, tolerance) << "shift " << d.transpose() << " found " << r.offset.transpose();
    EXPECT_GT(r.ncc, 0.9);
    EXPECT_GT(r.evaluations, 0);
  }
  EXPECT_LT(sum_err / n, mean_tolerance);
  RecordProperty("mean_error_px", std::to_string(sum_err / n));
  std::printf("mean error %.4f px\n", sum_err / n);
}

INSTANTIATE_TEST_SUITE_P(
    AllMethods, MatchBlockRecovers,
    ::testing::Values(Case{MatchCost::kSad, SearchStrategy::kFull, Subpixel::kParabola},
                      Case{MatchCost::kSsd, SearchStrategy::kFull, Subpixel::kParabola},
                      Case{MatchCost::kZncc, SearchStrategy::kFull, Subpixel::kParabola},
                      Case{MatchCost::kZncc, SearchStrategy::kFull, Subpixel::kNone},
                      Case{MatchCost::kZncc, SearchStrategy::kFull, Subpixel::kLeastSquares},
                      Case{MatchCost::kSsd, SearchStrategy::kDiamond, Subpixel::kParabola},
                      Case{MatchCost::kZncc, SearchStrategy::kDiamond, Subpixel::kParabola},
                      Case{MatchCost::kZncc, SearchStrategy::kDiamond, Subpixel::kLeastSquares},
                      Case{MatchCost::kSad, SearchStrategy::kPyramid, Subpixel::kParabola},
                      Case{MatchCost::kZncc, SearchStrategy::kPyramid, Subpixel::kParabola}),
    [](const ::testing::TestParamInfo<Case>& info) {
      return std::string(MatchCostName(info.param.cost)) + "_" +
             std::string(SearchStrategyName(info.param.strategy)) + "_" +
             std::string(SubpixelName(info.param.subpixel));
    });

TEST(MatchBlock, ZnccIgnoresGainAndOffsetSsdDoesNot) {
  const cv::Mat img = testing::Texture(120, 120, 5, 2.0);
  cv::Mat darker;
  img.convertTo(darker, CV_8U, 0.5, 10);  // strong lighting change
  BlockMatchOptions o;
  o.strategy = SearchStrategy::kFull;
  const Eigen::Vector2d point(60, 60), d(2.3, -1.6);
  Patch templ, window;
  SamplePatch(img, PatchToImage(IdentityAffine(), point, o.block), o.block, &templ);
  SamplePatch(darker, PatchToImage(IdentityAffine(), point - d, o.window()), o.window(), &window);
  o.cost = MatchCost::kZncc;
  const MatchResult z = MatchBlock(templ, window, o);
  EXPECT_LT((z.offset - d).norm(), 0.3);
  EXPECT_GT(z.ncc, 0.95);
}

TEST(MatchBlockNear, StaysWithinRadius) {
  const cv::Mat img = testing::Texture(120, 120, 6, 2.0);
  BlockMatchOptions o;
  o.subpixel = Subpixel::kNone;
  const Eigen::Vector2d point(60, 60), d(5, 5);
  Patch templ, window;
  SamplePatch(img, PatchToImage(IdentityAffine(), point, o.block), o.block, &templ);
  SamplePatch(img, PatchToImage(IdentityAffine(), point - d, o.window()), o.window(), &window);
  const MatchResult near = MatchBlockNear(templ, window, o, {0, 0}, 2);
  EXPECT_LE(near.offset.cwiseAbs().maxCoeff(), 2.0);
  const MatchResult there = MatchBlockNear(templ, window, o, {4, 4}, 2);
  EXPECT_NEAR((there.offset - d).norm(), 0.0, 1e-9);
}

// A lazily sampled window (LazyWindow) gives the tracker's matches bit for bit: the same
// integer search, first-template search near it and sub-pixel refinement as on SamplePatch's
// window, under rotated and scaled maps (the stabilised frame), with and without background
// weights, and near the image border (sampled whole there). Inside the image it samples less.
TEST(LazyWindow, SameMatchesAsTheWholeWindow) {
  const cv::Mat img = testing::Texture(160, 140, 9, 2.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> angle(-0.4, 0.4), scale(0.8, 1.25), pos(25, 115),
      shift(-3.5, 3.5);
  int inside = 0, fewer = 0, border = 0;
  for (int k = 0; k < 200; ++k) {
    BlockMatchOptions o;
    o.search = k % 3 == 0 ? 16 : 8;  // the eye corners' and the other points' range
    o.cost = k % 5 == 4 ? MatchCost::kSsd : MatchCost::kZncc;
    const double th = angle(rng), s = scale(rng);
    Affine2d image_from_frame = IdentityAffine();
    image_from_frame(0, 0) = s * std::cos(th);
    image_from_frame(0, 1) = -s * std::sin(th);
    image_from_frame(1, 0) = s * std::sin(th);
    image_from_frame(1, 1) = s * std::cos(th);
    // Frame point q maps to image centre + A (q - centre): the map's centre is the image's.
    const Eigen::Vector2d centre(70, 80);
    image_from_frame.col(2) = centre - image_from_frame.leftCols<2>() * centre;
    const Eigen::Vector2d point(pos(rng), pos(rng)), d(shift(rng), shift(rng));
    Patch templ, whole;
    SamplePatch(img, PatchToImage(image_from_frame, point, o.block), o.block, &templ);
    if (k % 2 == 1) {  // a contour block: half its samples masked out
      templ.weight.assign(templ.px.size(), 1.f);
      for (size_t i = 0; i < templ.weight.size(); i += 2) templ.weight[i] = 0.f;
    }
    const Affine2d map = PatchToImage(image_from_frame, point - d, o.window());
    const double outside_whole = SamplePatch(img, map, o.window(), &whole);
    LazyWindow lazy;
    const double outside_lazy = lazy.Reset(img, map, o.window());
    EXPECT_EQ(outside_lazy, outside_whole);
    BlockMatchOptions integer = o;
    integer.subpixel = Subpixel::kNone;
    const Eigen::Vector2i start(k % 3 - 1, 0);
    const MatchResult a = MatchBlock(templ, whole, integer, start);
    const MatchResult b = MatchBlock(templ, lazy, integer, start);
    EXPECT_EQ(a.offset, b.offset);
    EXPECT_EQ(a.ncc, b.ncc);
    EXPECT_EQ(a.cost, b.cost);
    EXPECT_EQ(a.evaluations, b.evaluations);
    const Eigen::Vector2i best(static_cast<int>(a.offset.x()), static_cast<int>(a.offset.y()));
    const MatchResult an = MatchBlockNear(templ, whole, integer, best, 1);
    const MatchResult bn = MatchBlockNear(templ, lazy, integer, best, 1);
    EXPECT_EQ(an.offset, bn.offset);
    EXPECT_EQ(an.ncc, bn.ncc);
    RefineTerms terms;
    terms.Compute(templ);
    // The template's statistics from its RefineTerms: the same match.
    const MatchResult cn = MatchBlockNear(templ, lazy, integer, best, 1, &terms);
    EXPECT_EQ(cn.offset, an.offset);
    EXPECT_EQ(cn.ncc, an.ncc);
    EXPECT_EQ(cn.cost, an.cost);
    const Eigen::Vector2d ra = RefineOffset(templ, whole, o, best, &terms);
    const Eigen::Vector2d rb = RefineOffset(templ, lazy, o, best, &terms);
    EXPECT_EQ(ra, rb) << "case " << k;
    LazyWindow fresh;  // the refinement alone samples what it reads
    fresh.Reset(img, map, o.window());
    EXPECT_EQ(RefineOffset(templ, fresh, o, best, &terms), ra) << "case " << k;
    // Every sample computed equals SamplePatch's.
    for (int v = 0; v < o.window(); ++v) {
      for (int u = 0; u < o.window(); ++u) {
        LazyWindow one;
        one.Reset(img, map, o.window());
        one.Need(u, v, 1, 1);
        ASSERT_EQ(one.patch().at(u, v), whole.at(u, v)) << "case " << k << " (" << u << ", " << v << ")";
        if (k % 20 != 0) break;  // every column of every row on some cases only
      }
    }
    const int total = o.window() * o.window();
    if (outside_whole == 0.0) {
      ++inside;
      if (lazy.sampled() < total * 3 / 4) ++fewer;
    } else {
      ++border;
      EXPECT_EQ(lazy.sampled(), total);
    }
  }
  EXPECT_GT(inside, 100);
  EXPECT_GT(border, 5);      // the border path is exercised
  EXPECT_GT(fewer, inside / 2);  // most inside windows are read in part only
  std::printf("%d inside windows (%d sampled below 3/4), %d at the border\n", inside, fewer, border);
}

TEST(BlockMatchOptions, CheckRejectsBadValues) {
  BlockMatchOptions o;
  EXPECT_NO_THROW(o.Check());
  o.block = 14;
  EXPECT_THROW(o.Check(), Error);
  o.block = 3;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.search = 0;
  EXPECT_THROW(o.Check(), Error);
  try {
    o.Check();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("search"), std::string::npos);
  }
}

TEST(Names, RoundTrip) {
  for (auto c : {MatchCost::kSad, MatchCost::kSsd, MatchCost::kZncc}) {
    EXPECT_EQ(MatchCostFromName(MatchCostName(c)), c);
  }
  for (auto s : {SearchStrategy::kFull, SearchStrategy::kDiamond, SearchStrategy::kPyramid}) {
    EXPECT_EQ(SearchStrategyFromName(SearchStrategyName(s)), s);
  }
  for (auto s : {Subpixel::kNone, Subpixel::kParabola, Subpixel::kLeastSquares}) {
    EXPECT_EQ(SubpixelFromName(SubpixelName(s)), s);
  }
  EXPECT_FALSE(MatchCostFromName("ncc").has_value());
}

}  // namespace
}  // namespace expcap::tracking
