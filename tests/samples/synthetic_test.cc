// Ground-truth properties of the synthetic clips, checked against the rendered pixels: the
// material under each truth point stays the same (template matching finds it where the truth
// says), eyes are where the truth says, expressions move the right points the right way, people
// differ, and everything is deterministic.
#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "expcap/base/error.h"
#include "expcap/landmarks/scheme.h"
#include "expcap/samples/synthetic.h"

namespace expcap::samples {
namespace {

using landmarks::Part;
using landmarks::Shape;

bool InPart(int i, Part p) { return landmarks::Point(i).part == p; }
bool NameHas(int i, std::string_view w) {
  return landmarks::Point(i).name.find(w) != std::string_view::npos;
}
bool IsEye(int i) { return InPart(i, Part::kEyeLeft) || InPart(i, Part::kEyeRight); }
bool IsBrow(int i) { return InPart(i, Part::kBrowLeft) || InPart(i, Part::kBrowRight); }

int ApexFrame(const ClipGenerator& g) {
  int best = 0;
  double best_a = -1;
  for (int k = 0; k < g.num_frames(); ++k) {
    const double a = IntensityAt(g.person(), g.options(), g.TimestampOf(k));
    if (a > best_a) best_a = a, best = k;
  }
  return best;
}

cv::Mat1f Gray(const cv::Mat& bgr) {
  cv::Mat g;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  cv::Mat1f f;
  g.convertTo(f, CV_32F);
  return f;
}

// Finds the 9x9 patch of `ref` centred at integer pixel `c` in `img` within +-radius of
// `guess` (normalised cross-correlation, sub-pixel by parabola fit). Returns the found centre.
cv::Point2d MatchPatch(const cv::Mat1f& ref, cv::Point c, const cv::Mat1f& img, cv::Point2d guess,
                       int radius) {
  constexpr int h = 4;
  const cv::Mat1f patch = ref(cv::Rect(c.x - h, c.y - h, 2 * h + 1, 2 * h + 1));
  const cv::Point g(cvRound(guess.x), cvRound(guess.y));
  const cv::Rect win(g.x - radius - h, g.y - radius - h, 2 * (radius + h) + 1, 2 * (radius + h) + 1);
  cv::Mat1f score;
  cv::matchTemplate(img(win), patch, score, cv::TM_CCOEFF_NORMED);
  cv::Point best;
  cv::minMaxLoc(score, nullptr, nullptr, nullptr, &best);
  auto parabola = [](float l, float m, float r) {
    const float d = l - 2 * m + r;
    return std::abs(d) < 1e-9f ? 0.0 : 0.5 * (l - r) / d;
  };
  double dx = 0, dy = 0;
  if (best.x > 0 && best.x < score.cols - 1) {
    dx = parabola(score(best.y, best.x - 1), score(best.y, best.x), score(best.y, best.x + 1));
  }
  if (best.y > 0 && best.y < score.rows - 1) {
    dy = parabola(score(best.y - 1, best.x), score(best.y, best.x), score(best.y + 1, best.x));
  }
  return {win.x + h + best.x + dx, win.y + h + best.y + dy};
}

struct MatchStats {
  std::vector<double> errors;
  double Median() const {
    std::vector<double> e = errors;
    std::nth_element(e.begin(), e.begin() + static_cast<long>(e.size() / 2), e.end());
    return e[e.size() / 2];
  }
  double Max() const { return *std::max_element(errors.begin(), errors.end()); }
};

ClipOptions QuietOptions(Expression e) {
  ClipOptions o;
  o.expression = e;
  o.frames = 50;
  return o;
}

TEST(Synthetic, ExpressionNamesRoundTrip) {
  for (Expression e : kAllExpressions) {
    const auto back = ExpressionFromName(ExpressionName(e));
    ASSERT_TRUE(back.has_value());
    EXPECT_EQ(*back, e);
  }
  EXPECT_FALSE(ExpressionFromName("joy").has_value());
}

TEST(Synthetic, MeanNeutralIsInTheFaceFrame) {
  const Shape m = MeanNeutralShape();
  EXPECT_NEAR(m.InterOcularDistance(), 1.0, 1e-3);
  const Eigen::Vector2d mid = 0.5 * (m[landmarks::kOuterEyeCornerLeft] + m[landmarks::kOuterEyeCornerRight]);
  EXPECT_LT(mid.norm(), 1e-3);
  EXPECT_LT(m[landmarks::kOuterEyeCornerLeft].x(), m[landmarks::kOuterEyeCornerRight].x());
  // y down: brows above the eyes above the nose above the mouth above the chin.
  EXPECT_LT(m.MeanOf(landmarks::PartPoints(Part::kBrowLeft)).y(), 0.0);
  EXPECT_GT(m[landmarks::kNoseBottom].y(), 0.3);
  EXPECT_GT(m[landmarks::kUpperLipTop].y(), m[landmarks::kNoseBottom].y());
  EXPECT_GT(m[landmarks::kChin].y(), m[landmarks::kLowerLipBottom].y());
}

TEST(Synthetic, SamePersonFromSameSeedOtherwiseDifferentGeometry) {
  const Person a = MakePerson(3, 11), b = MakePerson(3, 11);
  for (int i = 0; i < landmarks::kNumPoints; ++i) EXPECT_EQ(a.neutral_in_face[i], b.neutral_in_face[i]);
  // People differ in part shapes and arrangement: after removing position, rotation and scale
  // (normalised by IOD in the face frame), pairwise shape differences are clearly above zero but
  // every face stays close to the mean face.
  std::vector<Shape> unit;
  for (int id = 0; id < 8; ++id) {
    const Person p = MakePerson(id, 11);
    ASSERT_TRUE(p.neutral_in_face.AllFinite());
    EXPECT_NEAR(p.neutral_in_face.InterOcularDistance(), 100.0, 15.0);
    unit.push_back(p.neutral_in_face * (1.0 / p.neutral_in_face.InterOcularDistance()));
    EXPECT_LT(landmarks::NormalizedMeanError(unit.back(), MeanNeutralShape()), 0.12) << id;
  }
  for (size_t i = 0; i < unit.size(); ++i) {
    for (size_t j = i + 1; j < unit.size(); ++j) {
      EXPECT_GT(landmarks::NormalizedMeanError(unit[i], unit[j]), 0.012) << i << " vs " << j;
    }
  }
  // And in specific part features: mouth width relative to IOD spans a real range.
  double lo = 1e9, hi = -1e9;
  for (const Shape& s : unit) {
    const double w = (s[landmarks::kMouthCornerRight] - s[landmarks::kMouthCornerLeft]).norm();
    lo = std::min(lo, w), hi = std::max(hi, w);
  }
  EXPECT_GT(hi - lo, 0.05);
}

TEST(Synthetic, ExpressionsMoveTheRightPointsTheRightWay) {
  for (int id = 0; id < 10; ++id) {
    const Person p = MakePerson(id, 5);
    const Shape& n = p.neutral_in_face;
    const double iod = n.InterOcularDistance();
    auto shape = [&](Expression e) { return n + PersonExpressionDisplacement(p, e, 1.0); };
    auto brow_y = [](const Shape& s) {
      return 0.5 * (s.MeanOf(landmarks::PartPoints(Part::kBrowLeft)).y() +
                    s.MeanOf(landmarks::PartPoints(Part::kBrowRight)).y());
    };
    auto inner_brow_gap = [](const Shape& s) {
      Eigen::Vector2d l = Eigen::Vector2d::Zero(), r = Eigen::Vector2d::Zero();
      for (int i : landmarks::PartPoints(Part::kBrowLeft)) {
        if (NameHas(i, "inner")) l = s[i];
      }
      for (int i : landmarks::PartPoints(Part::kBrowRight)) {
        if (NameHas(i, "inner")) r = s[i];
      }
      return (r - l).norm();
    };
    auto eye_opening = [](const Shape& s) {  // mean upper-lower lid distance over both eyes
      double up = 0, low = 0;
      for (int i = 0; i < landmarks::kNumPoints; ++i) {
        if (!IsEye(i)) continue;
        if (NameHas(i, "upper")) up += s[i].y();
        if (NameHas(i, "lower")) low += s[i].y();
      }
      return (low - up) / 4.0;
    };
    const Shape neutral_at_apex = shape(Expression::kNeutral);
    for (int i = 0; i < landmarks::kNumPoints; ++i) EXPECT_EQ(neutral_at_apex[i], n[i]);

    const Shape happy = shape(Expression::kHappiness);
    const Eigen::Vector2d dl = happy[landmarks::kMouthCornerLeft] - n[landmarks::kMouthCornerLeft];
    const Eigen::Vector2d dr = happy[landmarks::kMouthCornerRight] - n[landmarks::kMouthCornerRight];
    EXPECT_LT(dl.y(), -0.04 * iod) << id;  // up
    EXPECT_LT(dr.y(), -0.04 * iod) << id;
    EXPECT_LT(dl.x(), -0.01 * iod) << id;  // out
    EXPECT_GT(dr.x(), 0.01 * iod) << id;

    const Shape surprise = shape(Expression::kSurprise);
    EXPECT_LT(brow_y(surprise), brow_y(n) - 0.05 * iod) << id;
    EXPECT_GT(surprise[landmarks::kChin].y(), n[landmarks::kChin].y() + 0.12 * iod) << id;
    EXPECT_GT(eye_opening(surprise), eye_opening(n)) << id;

    const Shape anger = shape(Expression::kAnger);
    EXPECT_GT(brow_y(anger), brow_y(n) + 0.02 * iod) << id;
    EXPECT_LT(inner_brow_gap(anger), inner_brow_gap(n) - 0.04 * iod) << id;
    EXPECT_LT(eye_opening(anger), eye_opening(n)) << id;

    const Shape fear = shape(Expression::kFear);
    EXPECT_LT(brow_y(fear), brow_y(n) - 0.03 * iod) << id;
    EXPECT_LT(inner_brow_gap(fear), inner_brow_gap(n)) << id;
    EXPECT_GT(eye_opening(fear), eye_opening(n) + 0.02 * iod) << id;
    // No expression folds the lids over each other.
    for (Expression e : kAllExpressions) EXPECT_GT(eye_opening(shape(e)), 0.015 * iod) << id;
  }
}

TEST(Synthetic, PersonalDisplacementScalesWithIntensityAndDiffersFromTheMean) {
  const Person a = MakePerson(0, 9), b = MakePerson(1, 9);
  const Shape half = PersonExpressionDisplacement(a, Expression::kSurprise, 0.5);
  const Shape full = PersonExpressionDisplacement(a, Expression::kSurprise, 1.0);
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    EXPECT_NEAR((full[i] - 2.0 * half[i]).norm(), 0.0, 1e-9);
  }
  const Shape fb = PersonExpressionDisplacement(b, Expression::kSurprise, 1.0);
  const Shape ua = full * (1.0 / a.neutral_in_face.InterOcularDistance());
  const Shape ub = fb * (1.0 / b.neutral_in_face.InterOcularDistance());
  double diff = 0;
  for (int i = 0; i < landmarks::kNumPoints; ++i) diff += (ua[i] - ub[i]).norm();
  EXPECT_GT(diff / landmarks::kNumPoints, 0.003);  // people move differently...
  const Shape mean = MeanExpressionDisplacement(Expression::kSurprise);
  double dev = 0, mag = 0;
  for (int i = 0; i < landmarks::kNumPoints; ++i) dev += (ua[i] - mean[i]).norm(), mag += mean[i].norm();
  EXPECT_LT(dev, 0.6 * mag);  // ...around the population mean
}

TEST(Synthetic, IntensityRisesToApexAndRelaxes) {
  const Person p = MakePerson(2, 3);
  ClipOptions o;
  o.frames = 75;
  double prev = 0, max_a = 0;
  int apex = -1;
  for (int k = 0; k < o.frames; ++k) {
    const double a = IntensityAt(p, o, k / o.fps);
    EXPECT_GE(a, 0.0);
    EXPECT_LE(a, 1.0);
    if (apex < 0) {
      EXPECT_GE(a, prev - 1e-12);  // monotone until the apex
    }
    if (a >= 1.0 && apex < 0) apex = k;
    prev = a, max_a = std::max(max_a, a);
  }
  EXPECT_EQ(IntensityAt(p, o, 0.0), 0.0);
  EXPECT_EQ(max_a, 1.0);
  EXPECT_GT(apex, 0);
  EXPECT_LT(IntensityAt(p, o, (o.frames - 1) / o.fps), 0.9);  // relaxing at the end
  o.relax = false;
  EXPECT_EQ(IntensityAt(p, o, (o.frames - 1) / o.fps), 1.0);
  // Per-person timing: onsets differ.
  const Person q = MakePerson(5, 3);
  EXPECT_NE(p.onset_delay_s, q.onset_delay_s);
}

TEST(Synthetic, OptionsAreChecked) {
  auto bad = [](auto mutate, const std::string& word) {
    ClipOptions o;
    mutate(o);
    try {
      o.Check();
      ADD_FAILURE() << "no error for " << word;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << e.what();
    }
  };
  bad([](ClipOptions& o) { o.width = 641; }, "width");
  bad([](ClipOptions& o) { o.height = 0; }, "height");
  bad([](ClipOptions& o) { o.frames = 0; }, "frames");
  bad([](ClipOptions& o) { o.fps = std::nan(""); }, "fps");
  bad([](ClipOptions& o) { o.noise_sigma = -1; }, "noise_sigma");
  bad([](ClipOptions& o) { o.head.rotation_deg = 90; }, "rotation_deg");
  bad([](ClipOptions& o) { o.iod_px = 300; }, "iod_px");
  bad([](ClipOptions& o) { o.crf = 99; }, "crf");
  EXPECT_NO_THROW(ClipOptions().Check());
  EXPECT_THROW(ClipGenerator(MakePerson(0, 1), [] { ClipOptions o; o.lighting_drift = 2; return o; }()),
               Error);
  Person broken = MakePerson(0, 1);
  broken.neutral_in_face[landmarks::kChin].x() = std::nan("");
  EXPECT_THROW(ClipGenerator(broken, ClipOptions()), Error);
  const ClipGenerator g(MakePerson(0, 1), QuietOptions(Expression::kNeutral));
  EXPECT_THROW(g.RenderFrame(g.num_frames()), Error);
  EXPECT_THROW(g.RenderFrame(-1), Error);
}

TEST(Synthetic, DeterministicFromSeed) {
  ClipOptions o = QuietOptions(Expression::kFear);
  o.head = {10, 4, 0.03, 2.0};
  o.noise_sigma = 3;
  o.lighting_drift = 0.5;
  const Person p = MakePerson(1, 42);
  const ClipGenerator a(p, o), b(MakePerson(1, 42), o);
  for (int k : {0, 17, 31}) {
    Shape ta, tb;
    const cv::Mat fa = a.RenderFrame(k, &ta), fb = b.RenderFrame(k, &tb);
    EXPECT_EQ(cv::norm(fa, fb, cv::NORM_INF), 0.0) << k;
    for (int i = 0; i < landmarks::kNumPoints; ++i) EXPECT_EQ(ta[i], tb[i]);
  }
  // Rendering order does not matter (noise has its own stream per frame).
  const cv::Mat late_first = a.RenderFrame(31);
  (void)a.RenderFrame(3);
  EXPECT_EQ(cv::norm(late_first, a.RenderFrame(31), cv::NORM_INF), 0.0);
  // Another clip seed changes head motion and noise, not the person.
  ClipOptions o2 = o;
  o2.seed = 2;
  const ClipGenerator c(p, o2);
  EXPECT_GT(cv::norm(a.RenderFrame(17), c.RenderFrame(17), cv::NORM_L1), 0.0);
  EXPECT_NE(a.ImageFromFace(17), c.ImageFromFace(17));
  EXPECT_EQ(a.TruthInFace(17)[5], c.TruthInFace(17)[5]);
}

TEST(Synthetic, TruthIsConsistentAcrossAccessors) {
  ClipOptions o = QuietOptions(Expression::kSurprise);
  o.head = {12, 5, 0.04, 2.5};
  const ClipGenerator g(MakePerson(4, 8), o);
  const Shape n = g.person().neutral_in_face;
  for (int i = 0; i < landmarks::kNumPoints; ++i) EXPECT_EQ(g.TruthInFace(0)[i], n[i]);
  const landmarks::ShapeSequence seq = g.TruthSequence("x.mp4");
  ASSERT_EQ(static_cast<int>(seq.frames.size()), g.num_frames());
  EXPECT_EQ(seq.meta.width, o.width);
  EXPECT_EQ(seq.meta.height, o.height);
  EXPECT_EQ(seq.meta.fps, o.fps);
  EXPECT_EQ(seq.meta.generator, "expcap synth");
  EXPECT_NE(seq.meta.settings_json.find("\"surprise\""), std::string::npos);
  for (int k : {0, 20, 49}) {
    Shape rendered;
    (void)g.RenderFrame(k, &rendered);
    const Shape applied = landmarks::Apply(g.ImageFromFace(k), g.TruthInFace(k));
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      EXPECT_NEAR((rendered[i] - applied[i]).norm(), 0.0, 1e-9);
      EXPECT_NEAR((seq.frames[static_cast<size_t>(k)].shape[i] - applied[i]).norm(), 0.0, 1e-9);
    }
    EXPECT_DOUBLE_EQ(seq.frames[static_cast<size_t>(k)].timestamp_s, k / o.fps);
    // The head motion is a similarity (uniform scale, rotation, translation).
    const landmarks::Affine2d a = g.ImageFromFace(k);
    EXPECT_NEAR(a(0, 0), a(1, 1), 1e-12);
    EXPECT_NEAR(a(0, 1), -a(1, 0), 1e-12);
    // Every point is inside the frame.
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      EXPECT_GT(rendered[i].x(), 10);
      EXPECT_LT(rendered[i].x(), o.width - 10);
      EXPECT_GT(rendered[i].y(), 10);
      EXPECT_LT(rendered[i].y(), o.height - 10);
    }
  }
}

TEST(Synthetic, RendersAtOtherSizesAndScales) {
  struct Case { int w, h; double iod; };
  for (const Case c : {Case{1280, 720, 150}, Case{128, 96, 30}, Case{480, 640, 120}}) {
    ClipOptions o = QuietOptions(Expression::kSurprise);
    o.width = c.w, o.height = c.h, o.iod_px = c.iod, o.frames = 12;
    o.head = {0.1 * c.iod, 5, 0.04, 1.0};
    o.noise_sigma = 2;
    const ClipGenerator g(MakePerson(1, 4), o);
    Shape t;
    const cv::Mat f = g.RenderFrame(11, &t);
    EXPECT_EQ(f.cols, c.w);
    EXPECT_EQ(f.rows, c.h);
    EXPECT_EQ(f.type(), CV_8UC3);
    ASSERT_TRUE(t.AllFinite());
    // The face is drawn at the requested scale.
    EXPECT_NEAR(t.InterOcularDistance() / c.iod, 1.0, 0.2);
  }
}

// The material around each truth point at the apex is the material around it in frame 0: a
// patch cut at the truth in frame 0 is found where the truth says in the apex frame. Eye and
// lip-edge points are left out (lids and the mouth cavity cover part of their surroundings).
void ExpectTextureFollowsTruth(Expression e, int person_id) {
  const ClipGenerator g(MakePerson(person_id, 21), QuietOptions(e));
  const int apex = ApexFrame(g);
  Shape t0, tk;
  const cv::Mat1f f0 = Gray(g.RenderFrame(0, &t0)), fk = Gray(g.RenderFrame(apex, &tk));
  MatchStats stats;
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    if (IsEye(i) || InPart(i, Part::kMouth) || InPart(i, Part::kJaw)) continue;
    const cv::Point c(cvRound(t0[i].x()), cvRound(t0[i].y()));
    const Eigen::Vector2d offset = t0[i] - Eigen::Vector2d(c.x, c.y);
    const cv::Point2d found = MatchPatch(f0, c, fk, {tk[i].x() - offset.x(), tk[i].y() - offset.y()}, 5);
    const double err = std::hypot(found.x + offset.x() - tk[i].x(), found.y + offset.y() - tk[i].y());
    stats.errors.push_back(err);
    // A rigid 9x9 patch cannot follow the skin's stretch exactly: ~0.5 px at brows moving by
    // 10 px; around the nose base the nostrils (dark, high-contrast) change shape as the wings
    // move. The median over all points is the tight bound.
    const double bound = (NameHas(i, "wing") || NameHas(i, "base")) ? 0.8 : 0.6;
    EXPECT_LT(err, bound) << ExpressionName(e) << " point " << i << " moved "
                        << (tk[i] - t0[i]).norm() << " px";
  }
  // Bilinear resampling at a new sub-pixel phase blurs the finest skin texture differently in
  // each frame, which alone costs ~0.1 px; the median stays well under a quarter pixel.
  EXPECT_LT(stats.Median(), 0.25) << ExpressionName(e);
  ::testing::Test::RecordProperty(std::string(ExpressionName(e)) + "_median_px", std::to_string(stats.Median()));
  ::testing::Test::RecordProperty(std::string(ExpressionName(e)) + "_max_px", std::to_string(stats.Max()));
}

TEST(SyntheticPixels, TextureFollowsTruthHappiness) { ExpectTextureFollowsTruth(Expression::kHappiness, 0); }
TEST(SyntheticPixels, TextureFollowsTruthSurprise) { ExpectTextureFollowsTruth(Expression::kSurprise, 1); }
TEST(SyntheticPixels, TextureFollowsTruthAnger) { ExpectTextureFollowsTruth(Expression::kAnger, 2); }

// A photographed face (MakePhotoPerson): here a drawn person's still frame serves as the photo,
// turned by 9 degrees and at 1.3x the clip's scale, so its points are exact. The clip shows the
// photo's own skin at the truth: a patch cut around each photo point is found where frame 0's
// truth says, and (the material staying under its point) frame 0's patch where the apex's says.
TEST(SyntheticPhoto, ClipOfAPhotoShowsThePhotoAtTheTruth) {
  ClipOptions still = QuietOptions(Expression::kNeutral);
  still.iod_px = 130;
  still.head = {0, 9, 0, 3.0};  // a constant in-plane turn: rotation 9 * sin(phase)
  still.frames = 1;
  const ClipGenerator drawn(MakePerson(4, 33), still);
  Shape photo_points;
  const cv::Mat photo = drawn.RenderFrame(0, &photo_points);
  const Person person = MakePhotoPerson(0, 33, photo, photo_points, 100.0, "drawn.png");
  // Upright and at the requested IOD in the face frame.
  EXPECT_NEAR(person.neutral_in_face.InterOcularDistance(), 100.0, 1e-9);
  EXPECT_NEAR(person.neutral_in_face[landmarks::kOuterEyeCornerLeft].y(), 0.0, 1e-9);
  EXPECT_NEAR(person.neutral_in_face[landmarks::kOuterEyeCornerRight].y(), 0.0, 1e-9);
  EXPECT_LT(person.neutral_in_face[landmarks::kOuterEyeCornerLeft].x(), 0.0);

  const ClipGenerator g(person, QuietOptions(Expression::kSurprise));
  EXPECT_NE(ClipSettingsJson(g.person(), g.options()).find("drawn.png"), std::string::npos);
  const int apex = ApexFrame(g);
  Shape t0, tk;
  const cv::Mat1f fp = Gray(photo), f0 = Gray(g.RenderFrame(0, &t0)), fk = Gray(g.RenderFrame(apex, &tk));
  // Frame 0 is the photo turned upright and scaled by 100 / 130 (QuietOptions: no head motion).
  cv::Mat1f photo_at_clip_scale;
  cv::resize(fp, photo_at_clip_scale, cv::Size(), 100.0 / 130.0, 100.0 / 130.0, cv::INTER_AREA);
  const double to_clip = 100.0 / 130.0;
  MatchStats from_photo, to_apex;
  double moved = 0;
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    if (IsEye(i) || InPart(i, Part::kMouth) || InPart(i, Part::kJaw)) continue;
    // The photo is turned by 9 degrees: compare orientation-free, against the photo scaled to
    // the clip and turned upright around the point.
    const double angle = std::atan2(photo_points[landmarks::kOuterEyeCornerRight].y() -
                                        photo_points[landmarks::kOuterEyeCornerLeft].y(),
                                    photo_points[landmarks::kOuterEyeCornerRight].x() -
                                        photo_points[landmarks::kOuterEyeCornerLeft].x());
    // cv::resize maps pixel centres: x' = (x + 0.5) s - 0.5.
    const cv::Point2f centre(static_cast<float>((photo_points[i].x() + 0.5) * to_clip - 0.5),
                             static_cast<float>((photo_points[i].y() + 0.5) * to_clip - 0.5));
    cv::Mat rot = cv::getRotationMatrix2D(centre, angle * 180.0 / CV_PI, 1.0);
    cv::Mat1f upright;
    cv::warpAffine(photo_at_clip_scale, upright, rot, photo_at_clip_scale.size(), cv::INTER_CUBIC);
    const cv::Point c(cvRound(centre.x), cvRound(centre.y));
    const Eigen::Vector2d off(centre.x - c.x, centre.y - c.y);
    const cv::Point2d found = MatchPatch(upright, c, f0, {t0[i].x() - off.x(), t0[i].y() - off.y()}, 4);
    from_photo.errors.push_back(std::hypot(found.x + off.x() - t0[i].x(), found.y + off.y() - t0[i].y()));

    const cv::Point c0(cvRound(t0[i].x()), cvRound(t0[i].y()));
    const Eigen::Vector2d off0 = t0[i] - Eigen::Vector2d(c0.x, c0.y);
    const cv::Point2d found_k = MatchPatch(f0, c0, fk, {tk[i].x() - off0.x(), tk[i].y() - off0.y()}, 5);
    to_apex.errors.push_back(std::hypot(found_k.x + off0.x() - tk[i].x(), found_k.y + off0.y() - tk[i].y()));
    moved = std::max(moved, (tk[i] - t0[i]).norm());
  }
  // Resampled twice (the photo into the texture, the texture into the frame) the finest texture
  // blurs: a fraction of a pixel (measured: median 0.14, worst 1.04 px at a brow's end), where a
  // photo slipped under its points would be off by pixels.
  EXPECT_LT(from_photo.Median(), 0.3);
  EXPECT_LT(from_photo.Max(), 1.5);
  EXPECT_GT(moved, 8.0);  // the surprise lifts the brows (12.6 px), and the skin with them
  EXPECT_LT(to_apex.Median(), 0.3);  // measured 0.16, worst 0.99 px
  EXPECT_LT(to_apex.Max(), 1.5);
}

TEST(SyntheticPhoto, BadPhotosAndPointsAreRefused) {
  const ClipGenerator drawn(MakePerson(4, 33), QuietOptions(Expression::kNeutral));
  Shape points;
  const cv::Mat photo = drawn.RenderFrame(0, &points);
  EXPECT_THROW(MakePhotoPerson(0, 1, cv::Mat(), points), Error);
  cv::Mat gray;
  cv::cvtColor(photo, gray, cv::COLOR_BGR2GRAY);
  EXPECT_THROW(MakePhotoPerson(0, 1, gray, points), Error);
  Shape nan = points;
  nan[30].x() = std::nan("");
  EXPECT_THROW(MakePhotoPerson(0, 1, photo, nan), Error);
  Shape outside = points;
  outside[8].y() = photo.rows + 5.0;
  EXPECT_THROW(MakePhotoPerson(0, 1, photo, outside), Error);
  Shape tiny = points;
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    tiny[i] = points[landmarks::kOuterEyeCornerLeft] + 0.05 * (points[i] - points[landmarks::kOuterEyeCornerLeft]);
  }
  EXPECT_THROW(MakePhotoPerson(0, 1, photo, tiny), Error);
  EXPECT_NO_THROW(MakePhotoPerson(0, 1, photo, points));
}

// With head motion: undo the known similarity of frame k (into frame 0's pose) and every
// interior point's patch lands on frame 0's truth.
TEST(SyntheticPixels, TextureFollowsHeadMotion) {
  ClipOptions o = QuietOptions(Expression::kNeutral);
  o.head = {14, 6, 0.05, 2.0};
  const ClipGenerator g(MakePerson(3, 21), o);
  Shape t0;
  const cv::Mat1f f0 = Gray(g.RenderFrame(0, &t0));
  MatchStats stats;
  for (int k : {12, 27, 40}) {
    Shape tk;
    const cv::Mat1f fk = Gray(g.RenderFrame(k, &tk));
    // frame-0 pixel q comes from frame-k pixel image_k(face_0(q)).
    const landmarks::Affine2d k_from_0 =
        landmarks::Compose(g.ImageFromFace(k), landmarks::Inverse(g.ImageFromFace(0)));
    cv::Mat m(2, 3, CV_64F);
    for (int r = 0; r < 2; ++r) for (int c = 0; c < 3; ++c) m.at<double>(r, c) = k_from_0(r, c);
    cv::Mat1f back;
    cv::warpAffine(fk, back, m, fk.size(), cv::INTER_CUBIC | cv::WARP_INVERSE_MAP);
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      if (!(IsBrow(i) || InPart(i, Part::kNose) || InPart(i, Part::kMouth))) continue;
      const cv::Point c(cvRound(t0[i].x()), cvRound(t0[i].y()));
      const cv::Point2d found = MatchPatch(f0, c, back, cv::Point2d(c.x, c.y), 4);
      const double err = std::hypot(found.x - c.x, found.y - c.y);
      stats.errors.push_back(err);
      EXPECT_LT(err, 0.5) << "frame " << k << " point " << i;
    }
  }
  EXPECT_LT(stats.Median(), 0.2);
}

// Eyes are where the truth says: the pupil (at the centre of the neutral truth outline; the
// eyeball moves with the head only) stays dark while the eye is open, the sclera between iris and
// corners is bright and colourless, and the lid above the truth outline is not the eye.
TEST(SyntheticPixels, EyesAreWhereTheTruthSays) {
  for (int id = 0; id < 4; ++id) {
    for (Expression e : {Expression::kNeutral, Expression::kSurprise, Expression::kAnger}) {
      const ClipGenerator g(MakePerson(id, 13), QuietOptions(e));
      Shape t0, t;
      (void)g.RenderFrame(0, &t0);
      const cv::Mat frame = g.RenderFrame(ApexFrame(g), &t);
      cv::Mat gray;
      cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
      auto lum = [&](const Eigen::Vector2d& p) {
        return static_cast<int>(gray.at<uchar>(cvRound(p.y()), cvRound(p.x())));
      };
      for (Part part : {Part::kEyeLeft, Part::kEyeRight}) {
        const auto pts = landmarks::PartPoints(part);
        Eigen::Vector2d inner = Eigen::Vector2d::Zero(), outer = Eigen::Vector2d::Zero();
        Eigen::Vector2d upper = Eigen::Vector2d::Zero(), lower = Eigen::Vector2d::Zero();
        for (int i : pts) {
          if (NameHas(i, "inner")) inner = t[i];
          if (NameHas(i, "outer")) outer = t[i];
          if (NameHas(i, "upper")) upper += 0.5 * t[i];
          if (NameHas(i, "lower")) lower += 0.5 * t[i];
        }
        const int pupil = lum(t0.MeanOf(pts));
        const std::string what = "person " + std::to_string(id) + " " + std::string(ExpressionName(e));
        EXPECT_LT(pupil, 60) << what;
        if (e != Expression::kAnger) {  // tightened lids shade the narrow sclera
          for (double f : {0.2, 0.8}) {
            const Eigen::Vector2d on_line = outer + f * (inner - outer);
            const Eigen::Vector2d p =
                on_line + 4 * f * (1 - f) * (0.5 * (upper + lower) - 0.5 * (inner + outer));
            const cv::Vec3b c = frame.at<cv::Vec3b>(cvRound(p.y()), cvRound(p.x()));
            EXPECT_GT(lum(p), pupil + 60) << what << " f=" << f;
            EXPECT_LT(std::abs(c[2] - c[0]), 45) << what << " f=" << f;
          }
        }
        const double width = (inner - outer).norm();
        EXPECT_GT(lum(upper + Eigen::Vector2d(0, -0.3 * width)), pupil + 25) << what;
      }
    }
  }
}

// The pupil's centre in `frame`: the centroid of the darkest pixels well inside the eye outline.
Eigen::Vector2d PupilCentre(const cv::Mat& frame, const Shape& truth, Part part) {
  cv::Mat gray;
  cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
  std::vector<cv::Point> outline;
  for (int i : landmarks::PartPoints(part)) outline.emplace_back(cvRound(truth[i].x()), cvRound(truth[i].y()));
  const cv::Rect box = cv::boundingRect(outline);
  std::vector<std::pair<cv::Point, int>> inside;
  int darkest = 255;
  for (int y = box.y; y < box.br().y; ++y) {
    for (int x = box.x; x < box.br().x; ++x) {
      // 3 px inside the outline: the lash line drawn along the upper lid is not the pupil.
      if (cv::pointPolygonTest(outline, cv::Point2f(static_cast<float>(x), static_cast<float>(y)), true) > 3) {
        inside.emplace_back(cv::Point(x, y), gray.at<uchar>(y, x));
        darkest = std::min(darkest, inside.back().second);
      }
    }
  }
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  int n = 0;
  for (const auto& [p, v] : inside) {
    if (v < darkest + 25) sum += Eigen::Vector2d(p.x, p.y), ++n;
  }
  return n > 0 ? Eigen::Vector2d(sum / n) : Eigen::Vector2d::Constant(std::nan(""));
}

// With a head turn the eyeballs turn with the head, as the lids around them do (their layer is a
// plane at the lids' depth, turned); they used to keep their unturned place, 0.01-0.04 IOD away
// at 20 degrees.
TEST(SyntheticPixels, PupilsTurnWithTheHead) {
  ClipOptions o = QuietOptions(Expression::kNeutral);
  o.frames = 100;
  o.noise_sigma = 0;
  o.lighting_drift = 0;
  ClipOptions turning = o;
  turning.yaw_deg = 20;
  for (int id = 0; id < 3; ++id) {
    const Person person = MakePerson(id, 13);
    const ClipGenerator still(person, o), turned(person, turning);
    // The frame turned furthest: the nose tip's largest shift from the eye corners' midpoint.
    int k = 0;
    double shift_max = -1;
    for (int j = 0; j < o.frames; ++j) {
      const Shape a = turned.TruthInFace(j), b = still.TruthInFace(j);
      const double shift = std::abs((a[29].x() - 0.5 * (a[35].x() + a[44].x())) -
                                    (b[29].x() - 0.5 * (b[35].x() + b[44].x())));
      if (shift > shift_max) shift_max = shift, k = j;
    }
    ASSERT_GT(shift_max, 0.15 * person.neutral_in_face.InterOcularDistance());
    Shape ta, tb;
    const cv::Mat fa = turned.RenderFrame(k, &ta), fb = still.RenderFrame(k, &tb);
    const double iod = tb.InterOcularDistance();
    double lids_moved = 0;  // px
    for (Part part : {Part::kEyeLeft, Part::kEyeRight}) {
      Eigen::Vector2d lids = Eigen::Vector2d::Zero();  // the turn's mean motion of the four lid points
      for (int i : landmarks::PartPoints(part)) {
        if (NameHas(i, "upper") || NameHas(i, "lower")) lids += 0.25 * (ta[i] - tb[i]);
      }
      const Eigen::Vector2d moved = PupilCentre(fa, ta, part) - PupilCentre(fb, tb, part);
      const std::string what = "person " + std::to_string(id) + " frame " + std::to_string(k);
      ASSERT_TRUE(moved.allFinite()) << what;
      // Measured: within 0.15-0.4 px of the lids on the eye whose outer corner moves out, 0.4-1.1
      // px on the other (its corner, deeper than the lids, moves in over the iris's edge).
      EXPECT_LT((moved - lids).norm(), 0.012 * iod) << what << ": pupil " << moved.transpose()
                                                    << " px, lids " << lids.transpose() << " px";
      lids_moved = std::max(lids_moved, lids.norm());
    }
    EXPECT_GT(lids_moved, 0.025 * iod);  // a pupil that stayed put would be this far off
  }
}

TEST(SyntheticPixels, MouthCavityOnlyWhenLipsPart) {
  const ClipGenerator g(MakePerson(0, 13), QuietOptions(Expression::kSurprise));
  Shape t0, tk;
  const cv::Mat f0 = g.RenderFrame(0, &t0), fk = g.RenderFrame(ApexFrame(g), &tk);
  // Between the lips' centres: lip at rest, dark cavity (or teeth) at the apex.
  auto at = [](const cv::Mat& f, const Eigen::Vector2d& p) {
    return f.at<cv::Vec3b>(cvRound(p.y()), cvRound(p.x()));
  };
  const Eigen::Vector2d mid0 = 0.5 * (t0[landmarks::kUpperLipTop] + t0[landmarks::kLowerLipBottom]);
  const Eigen::Vector2d lower_mid =
      tk[landmarks::kUpperLipTop] + 0.7 * (tk[landmarks::kLowerLipBottom] - tk[landmarks::kUpperLipTop]);
  const cv::Vec3b rest = at(f0, mid0), open = at(fk, lower_mid);
  EXPECT_LT(open[0] + open[1] + open[2], rest[0] + rest[1] + rest[2]);
  EXPECT_GT((tk[landmarks::kLowerLipBottom] - tk[landmarks::kUpperLipTop]).norm(),
            1.5 * (t0[landmarks::kLowerLipBottom] - t0[landmarks::kUpperLipTop]).norm());
}

TEST(SyntheticPixels, BackgroundIsNotSkinColoured) {
  const ClipGenerator g(MakePerson(2, 13), QuietOptions(Expression::kNeutral));
  const cv::Mat f = g.RenderFrame(0);
  cv::Mat ycrcb;
  cv::cvtColor(f, ycrcb, cv::COLOR_BGR2YCrCb);
  // The common skin box (Cr 135..180, Cb 85..135) holds most face pixels and few corner pixels.
  auto skin_fraction = [&](cv::Rect r) {
    int n = 0;
    for (int y = r.y; y < r.y + r.height; ++y) {
      for (int x = r.x; x < r.x + r.width; ++x) {
        const cv::Vec3b v = ycrcb.at<cv::Vec3b>(y, x);
        n += (v[1] >= 135 && v[1] <= 180 && v[2] >= 85 && v[2] <= 135) ? 1 : 0;
      }
    }
    return static_cast<double>(n) / r.area();
  };
  EXPECT_LT(skin_fraction(cv::Rect(0, 0, 80, 80)), 0.05);
  EXPECT_LT(skin_fraction(cv::Rect(f.cols - 80, 0, 80, 80)), 0.05);
  Shape t;
  (void)g.RenderFrame(0, &t);
  const Eigen::Vector2d cheek =
      0.5 * (t[landmarks::kNoseBottom] + t[landmarks::PartPoints(Part::kJaw)[3]]);
  EXPECT_GT(skin_fraction(cv::Rect(cvRound(cheek.x()) - 8, cvRound(cheek.y()) - 8, 16, 16)), 0.8);
}

// The talking-face extensions (issue 7): each does what it says to the truth, and is off by
// default (a clip without them is unchanged).
TEST(Synthetic, YawBlinksTalkingAndMotionBlur) {
  const Person person = MakePerson(0, 11);
  ClipOptions base;
  base.width = 320;
  base.height = 240;
  base.iod_px = 70;
  base.frames = 100;
  base.expression = Expression::kNeutral;
  base.head.translation_px = 20;
  const ClipGenerator plain(person, base);
  ClipOptions o = base;
  o.yaw_deg = 20;
  o.blink_every_s = 1.0;
  o.talk = 0.2;
  const ClipGenerator rich(person, o);
  const double iod = person.neutral_in_face.InterOcularDistance();
  double max_nose_shift = 0, min_lid_gap = 1e9, max_mouth_open = 0;
  for (int k = 0; k < o.frames; ++k) {
    const landmarks::Shape a = plain.TruthInFace(k), b = rich.TruthInFace(k);
    // Yaw: the nose tip (in front of the eyes) moves sideways relative to the eye corners.
    const double eyes_a = 0.5 * (a[35].x() + a[44].x()), eyes_b = 0.5 * (b[35].x() + b[44].x());
    max_nose_shift = std::max(max_nose_shift, std::abs((b[29].x() - eyes_b) - (a[29].x() - eyes_a)));
    min_lid_gap = std::min(min_lid_gap, (b[40].y() - b[36].y()) / (a[40].y() - a[36].y()));
    max_mouth_open = std::max(max_mouth_open, (b[56].y() - a[56].y()) / iod);
    // Lids never cross (the closed eye keeps a sliver).
    EXPECT_GT(b[40].y(), b[36].y()) << k;
    EXPECT_GT(b[45].y(), b[43].y()) << k;
  }
  // Nose tip 0.55 IOD in front, outer eye corners 0.15 behind the eye plane, at up to 20 degrees:
  // (0.55 + 0.15) * sin(20 deg) = 0.24 IOD at the extreme.
  EXPECT_GT(max_nose_shift, 0.15 * iod);
  EXPECT_LT(max_nose_shift, 0.25 * iod);
  EXPECT_LT(min_lid_gap, 0.2);   // a blink closes the eye
  EXPECT_GT(max_mouth_open, 0.1);  // the lower lip goes down by up to talk IOD
  EXPECT_LE(max_mouth_open, 0.2 + 1e-9);
  // Motion blur smears the frame but not the truth; without it the frame is unchanged.
  ClipOptions blurred = base;
  blurred.motion_blur = 1.0;
  const ClipGenerator blur(person, blurred);
  int moving = 0;
  for (int k : {5, 30, 60}) {
    landmarks::Shape t0, t1;
    const cv::Mat f0 = plain.RenderFrame(k, &t0), f1 = blur.RenderFrame(k, &t1);
    EXPECT_LT(landmarks::NormalizedMeanError(t0, t1), 1e-12);
    const double diff = cv::norm(f0, f1, cv::NORM_L1) / f0.total();
    if (diff > 0.5) ++moving;
  }
  EXPECT_GE(moving, 2);
  EXPECT_EQ(cv::norm(plain.RenderFrame(7), ClipGenerator(person, base).RenderFrame(7), cv::NORM_INF), 0);
}

}  // namespace
}  // namespace expcap::samples
