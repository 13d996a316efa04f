// dlib face detection + 68-point shape predictor mapped to the 59 points, on real clip frames
// (skipped without shared/data), on images without a face, and the error paths; plus the
// colour segmentation of paper 6.1 step 1 checked against dlib's face box on real frames.
#include "expcap/tracking/face_detector.h"
#include "expcap/tracking/shape_cascade.h"

#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "expcap/base/error.h"
#include "expcap/capture/skin_segmentation.h"
#include "expcap/capture/video_reader.h"
#include "expcap/landmarks/formats.h"
#include "expcap/landmarks/scheme.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap::tracking {
namespace {

namespace lm = expcap::landmarks;

struct ClipFrame {
  std::string name;
  cv::Mat bgr;
};

// Frame 0 and a frame at ~40% of every real clip, decoded once for the whole test binary.
const std::vector<ClipFrame>& RealFrames() {
  static const std::vector<ClipFrame> frames = [] {
    std::vector<ClipFrame> out;
    const auto dir = expcap::testing::SharedDataDir() / "videos";
    std::vector<std::filesystem::path> clips;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      if (e.path().extension() == ".mp4") clips.push_back(e.path());
    }
    std::sort(clips.begin(), clips.end());
    for (const auto& clip : clips) {
      auto reader = capture::VideoReader::Open(clip);
      capture::Frame f;
      if (reader->Read(&f)) out.push_back({clip.stem().string() + "@0", f.bgr.clone()});
      const double t = 0.4 * reader->info().duration_s;
      reader->SeekTo(t);
      if (reader->Read(&f)) out.push_back({clip.stem().string() + "@" + std::to_string(f.index), f.bgr.clone()});
    }
    return out;
  }();
  return frames;
}

FaceLandmarkDetector& SharedDetector() {
  static FaceLandmarkDetector detector;
  return detector;
}

// Upright-face geometry of the 59 points (image convention: x right, y down).
void ExpectPlausibleFace(const lm::Shape& s, const cv::Rect& box) {
  ASSERT_TRUE(s.AllFinite());
  const double grow = 0.3 * box.width;
  for (int i = 0; i < lm::kNumPoints; ++i) {
    EXPECT_GT(s[i].x(), box.x - grow) << "point " << i;
    EXPECT_LT(s[i].x(), box.x + box.width + grow) << "point " << i;
    EXPECT_GT(s[i].y(), box.y - grow) << "point " << i;
    EXPECT_LT(s[i].y(), box.y + box.height + grow) << "point " << i;
  }
  EXPECT_LT(s[lm::kOuterEyeCornerLeft].x(), s[lm::kInnerEyeCornerLeft].x());
  EXPECT_LT(s[lm::kInnerEyeCornerLeft].x(), s[lm::kInnerEyeCornerRight].x());
  EXPECT_LT(s[lm::kInnerEyeCornerRight].x(), s[lm::kOuterEyeCornerRight].x());
  EXPECT_LT(s[lm::kMouthCornerLeft].x(), s[lm::kMouthCornerRight].x());
  const auto arr = s.ArrangementPoints();
  const auto idx = [](lm::ArrangementPoint p) { return static_cast<size_t>(p); };
  EXPECT_LT(arr[idx(lm::ArrangementPoint::kBrowLeft)].y(), arr[idx(lm::ArrangementPoint::kEyeLeft)].y());
  EXPECT_LT(arr[idx(lm::ArrangementPoint::kBrowRight)].y(), arr[idx(lm::ArrangementPoint::kEyeRight)].y());
  const double eye_y = 0.5 * (arr[idx(lm::ArrangementPoint::kEyeLeft)].y() + arr[idx(lm::ArrangementPoint::kEyeRight)].y());
  EXPECT_LT(eye_y, s[lm::kNoseBottom].y());
  EXPECT_LT(s[lm::kNoseBottom].y(), s[lm::kUpperLipTop].y());
  EXPECT_LT(s[lm::kUpperLipTop].y(), s[lm::kLowerLipBottom].y());
  EXPECT_LT(s[lm::kLowerLipBottom].y(), s[lm::kChin].y());
  const double iod = s.InterOcularDistance();
  EXPECT_GT(iod, 0.3 * box.width);
  EXPECT_LT(iod, 0.75 * box.width);
}

double IoU(const cv::Rect& a, const cv::Rect& b) {
  const double inter = (a & b).area();
  return inter / (a.area() + b.area() - inter);
}

TEST(FaceDetector, FindsOneFaceOnRealFrames) {
  EXPCAP_REQUIRE_SHARED_DATA("videos");
  ASSERT_GE(RealFrames().size(), 7u);
  for (const auto& frame : RealFrames()) {
    SCOPED_TRACE(frame.name);
    const auto dets = SharedDetector().Detect(frame.bgr);
    ASSERT_EQ(dets.size(), 1u);
    const Detection& d = dets[0];
    EXPECT_GT(d.score, 0.0);
    EXPECT_GT((d.box & cv::Rect(0, 0, frame.bgr.cols, frame.bgr.rows)).area(), 0.8 * d.box.area());
    ExpectPlausibleFace(d.shape_in_image, d.box);
    const auto largest = SharedDetector().DetectLargest(frame.bgr);
    ASSERT_TRUE(largest.has_value());
    EXPECT_EQ(largest->box, d.box);
  }
}

TEST(FaceDetector, RefitInDetectionBoxReproducesShape) {
  EXPCAP_REQUIRE_SHARED_DATA("videos");
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> shift(-0.05, 0.05);
  for (const auto& frame : RealFrames()) {
    SCOPED_TRACE(frame.name);
    const auto d = SharedDetector().DetectLargest(frame.bgr);
    ASSERT_TRUE(d.has_value());
    const Detection same = SharedDetector().Refit(frame.bgr, d->box);
    EXPECT_EQ(same.box, d->box);
    EXPECT_LT(lm::NormalizedMeanError(same.shape_in_image, d->shape_in_image), 1e-9);
    // A box moved by up to 5% of its size gives nearly the same points.
    const cv::Rect moved(d->box.x + static_cast<int>(shift(rng) * d->box.width),
                         d->box.y + static_cast<int>(shift(rng) * d->box.height), d->box.width, d->box.height);
    const Detection near = SharedDetector().Refit(frame.bgr, moved);
    EXPECT_LT(lm::NormalizedMeanError(near.shape_in_image, d->shape_in_image), 0.06);
    // The box derived from the points (the mean shape laid on the eye corners and nose) is close
    // to the detector's (its side 0.94-1.05x the detector's on average per clip, sd ~7 %), and
    // refitting in it returns nearly the same points, which is what tracking by refit relies on.
    const cv::Rect derived = DlibBoxFromShape(d->shape_in_image);
    EXPECT_GT(IoU(derived, d->box), 0.55);
    EXPECT_LT(lm::NormalizedMeanError(SharedDetector().Refit(frame.bgr, derived).shape_in_image,
                                      d->shape_in_image), 0.06);
  }
}

// DlibBoxFromShape is the box in which the predictor's own starting shape (its mean shape) lies
// on the face's eye corners and nose: the mean shape put into a box gives that box back,
// whatever the box's size and place.
TEST(FaceDetector, BoxPointsAreThePredictorsMeanShape) {
  const auto model = ShapeCascade::Load(FaceDetectorOptions{}.model_path);
  const std::vector<float>& mean = model->mean_shape();
  ASSERT_EQ(mean.size(), 2u * lm::kNumIbugPoints);
  for (const cv::Rect box : {cv::Rect(10, 20, 101, 101), cv::Rect(-30, 5, 250, 250),
                             cv::Rect(300, 200, 61, 61)}) {
    std::vector<Eigen::Vector2d> ibug(lm::kNumIbugPoints);
    for (size_t i = 0; i < ibug.size(); ++i) {
      ibug[i] = {box.x + mean[2 * i] * (box.width - 1), box.y + mean[2 * i + 1] * (box.height - 1)};
    }
    EXPECT_EQ(DlibBoxFromShape(lm::ShapeFromIbug68(ibug)), box);
  }
}

TEST(FaceDetector, DownscaledDetectionMatchesFullResolution) {
  EXPCAP_REQUIRE_SHARED_DATA("videos");
  FaceDetectorOptions full_options;
  full_options.detect_max_side = 0;
  FaceLandmarkDetector full(full_options);
  FaceDetectorOptions small_options;
  small_options.detect_max_side = 240;
  small_options.retry_full_resolution = false;
  FaceLandmarkDetector small(small_options);
  for (const auto& frame : RealFrames()) {
    SCOPED_TRACE(frame.name);
    const auto a = full.DetectLargest(frame.bgr);
    const auto b = small.DetectLargest(frame.bgr);
    ASSERT_TRUE(a.has_value());
    ASSERT_TRUE(b.has_value());
    EXPECT_GT(IoU(a->box, b->box), 0.45);  // pyramid steps of 5/6 and 8-px HOG cells
    EXPECT_LT(lm::NormalizedMeanError(b->shape_in_image, a->shape_in_image), 0.1);
  }
}

TEST(FaceDetector, GrayInputGivesSameFaces) {
  EXPCAP_REQUIRE_SHARED_DATA("videos");
  const auto& frame = RealFrames().front();
  cv::Mat gray;
  cv::cvtColor(frame.bgr, gray, cv::COLOR_BGR2GRAY);
  const auto a = SharedDetector().DetectLargest(frame.bgr);
  const auto b = SharedDetector().DetectLargest(gray);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->box, b->box);
  EXPECT_LT(lm::NormalizedMeanError(b->shape_in_image, a->shape_in_image), 0.02);
}

TEST(FaceDetector, NoFaceInBlankOrNoise) {
  const cv::Mat blank = cv::Mat::zeros(480, 640, CV_8UC3);
  EXPECT_TRUE(SharedDetector().Detect(blank).empty());
  EXPECT_FALSE(SharedDetector().DetectLargest(blank).has_value());
  cv::Mat noise(480, 640, CV_8UC3);
  cv::randu(noise, 0, 255);
  EXPECT_TRUE(SharedDetector().Detect(noise).empty());
  cv::Mat grey(300, 400, CV_8UC1, cv::Scalar(128));
  EXPECT_TRUE(SharedDetector().Detect(grey).empty());
}

TEST(FaceDetector, MissingModelIsClearError) {
  FaceDetectorOptions options;
  options.model_path = "/nonexistent/shape_predictor_68_face_landmarks.dat";
  try {
    FaceLandmarkDetector detector(options);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("libdlib-data"), std::string::npos) << msg;
    EXPECT_NE(msg.find("/nonexistent/shape_predictor_68_face_landmarks.dat"), std::string::npos) << msg;
  }
}

TEST(FaceDetector, CorruptModelIsClearError) {
  expcap::testing::TempDir dir;
  const auto path = dir / "broken.dat";
  std::ofstream(path) << "this is not a dlib model";
  FaceDetectorOptions options;
  options.model_path = path;
  try {
    FaceLandmarkDetector detector(options);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("broken.dat"), std::string::npos) << e.what();
  }
}

TEST(FaceDetector, BadInputAndOptionsAreErrors) {
  EXPECT_THROW(SharedDetector().Detect(cv::Mat()), Error);
  EXPECT_THROW(SharedDetector().Detect(cv::Mat::zeros(100, 100, CV_32FC3)), Error);
  const cv::Mat img = cv::Mat::zeros(100, 100, CV_8UC3);
  EXPECT_THROW(SharedDetector().Refit(img, cv::Rect(200, 200, 50, 50)), Error);
  EXPECT_THROW(SharedDetector().Refit(img, cv::Rect(10, 10, 0, 50)), Error);
  FaceDetectorOptions bad;
  bad.upsample = 7;
  EXPECT_THROW(bad.Check(), Error);
  bad = {};
  bad.detect_max_side = 10;
  EXPECT_THROW(bad.Check(), Error);
  lm::Shape nan_shape;
  EXPECT_THROW(DlibBoxFromShape(nan_shape), Error);
}

// The generated faces of expcap::samples (needed for `--init auto` on generated videos): dlib
// finds them, neutral and at the apex, with and without head motion, and its points are close to
// the exact truth (measured: NME ~0.03 of the IOD at IOD 100 px).
TEST(FaceDetector, FindsSyntheticFacesCloseToTruth) {
  for (int p = 0; p < 3; ++p) {
    const samples::Person person = samples::MakePerson(p, 500 + static_cast<uint64_t>(p));
    samples::ClipOptions options;
    options.frames = 40;
    options.expression = p == 1 ? samples::Expression::kSurprise : samples::Expression::kHappiness;
    if (p == 2) {
      options.head.translation_px = 30;
      options.head.rotation_deg = 10;
      options.head.scale = 0.1;
    }
    const samples::ClipGenerator gen(person, options);
    for (int k : {0, 20, 39}) {
      SCOPED_TRACE("person " + std::to_string(p) + " frame " + std::to_string(k));
      lm::Shape truth;
      const cv::Mat bgr = gen.RenderFrame(k, &truth);
      const auto d = SharedDetector().DetectLargest(bgr);
      ASSERT_TRUE(d.has_value());
      EXPECT_LT(lm::NormalizedMeanError(d->shape_in_image, truth), 0.08);
      ExpectPlausibleFace(d->shape_in_image, d->box);
    }
  }
}

// DetectNear scans only the pyramid levels of faces near the expected size, on the pictures the
// whole pyramid scans: the face comes out with the whole pyramid's box and score from the box of
// its points, and from that box 0.8x or 1.25x too small or large (a
// lost track's last shape is off).
void ExpectNearGivesWholePyramidsFace(const cv::Mat& bgr) {
  const auto whole = SharedDetector().DetectLargest(bgr);
  ASSERT_TRUE(whole.has_value());
  const cv::Rect derived = DlibBoxFromShape(whole->shape_in_image);
  for (double f : {1.0, 0.8, 1.25}) {
    SCOPED_TRACE("expected box scaled by " + std::to_string(f));
    const cv::Point2d c(derived.x + 0.5 * derived.width, derived.y + 0.5 * derived.height);
    const int side = static_cast<int>(std::lround(f * derived.width));
    const cv::Rect expected(static_cast<int>(c.x - 0.5 * side), static_cast<int>(c.y - 0.5 * side),
                            side, side);
    const auto near = SharedDetector().DetectNear(bgr, expected);
    ASSERT_TRUE(near.has_value());
    EXPECT_EQ(near->box, whole->box);
    EXPECT_DOUBLE_EQ(near->score, whole->score);
    EXPECT_LT(lm::NormalizedMeanError(near->shape_in_image, whole->shape_in_image), 1e-12);
  }
}

TEST(FaceDetector, DetectNearGivesTheWholePyramidsFaceOnGeneratedFrames) {
  for (int p = 0; p < 3; ++p) {
    const samples::Person person = samples::MakePerson(p, 700 + static_cast<uint64_t>(p));
    samples::ClipOptions options;
    options.frames = 40;
    options.head.translation_px = 30;
    options.head.rotation_deg = 10;
    options.head.scale = 0.2;
    const samples::ClipGenerator gen(person, options);
    for (int k : {0, 13, 27}) {
      SCOPED_TRACE("person " + std::to_string(p) + " frame " + std::to_string(k));
      ExpectNearGivesWholePyramidsFace(gen.RenderFrame(k, nullptr));
    }
  }
}

TEST(FaceDetector, DetectNearGivesTheWholePyramidsFaceOnRealFrames) {
  EXPCAP_REQUIRE_SHARED_DATA("videos");
  for (const auto& frame : RealFrames()) {
    SCOPED_TRACE(frame.name);
    ExpectNearGivesWholePyramidsFace(frame.bgr);
  }
}

TEST(FaceDetector, DetectNearLooksEverywhereWhenNoFaceIsNearTheBox) {
  const samples::ClipGenerator gen(samples::MakePerson(0, 9), samples::ClipOptions{});
  const cv::Mat bgr = gen.RenderFrame(0, nullptr);
  const auto whole = SharedDetector().DetectLargest(bgr);
  ASSERT_TRUE(whole.has_value());
  // A small box in a corner: no face at its size or place; the whole pyramid finds the face.
  const auto near = SharedDetector().DetectNear(bgr, cv::Rect(0, 0, 20, 20));
  ASSERT_TRUE(near.has_value());
  EXPECT_EQ(near->box, whole->box);
  // No face at all: none.
  const cv::Mat blank(bgr.size(), CV_8UC3, cv::Scalar(128, 128, 128));
  EXPECT_FALSE(SharedDetector().DetectNear(blank, whole->box).has_value());
  // Redetect: near the last shape's box, or the whole picture without a last shape.
  const auto again = Redetect(SharedDetector(), bgr, whole->shape_in_image);
  ASSERT_TRUE(again.has_value());
  EXPECT_LT(lm::NormalizedMeanError(*again, whole->shape_in_image), 1e-12);
  const auto first = Redetect(SharedDetector(), bgr, std::nullopt);
  ASSERT_TRUE(first.has_value());
  EXPECT_LT(lm::NormalizedMeanError(*first, whole->shape_in_image), 1e-9);
}

// Paper 6.1 step 1 on real frames: the colour model learned in dlib's face box segments a
// region whose box contains the face box.
TEST(FaceSegmentationOnRealFrames, MaskBoxContainsDlibFaceBox) {
  EXPCAP_REQUIRE_SHARED_DATA("videos");
  for (const auto& frame : RealFrames()) {
    SCOPED_TRACE(frame.name);
    const auto d = SharedDetector().DetectLargest(frame.bgr);
    ASSERT_TRUE(d.has_value());
    const cv::Rect face = d->box & cv::Rect(0, 0, frame.bgr.cols, frame.bgr.rows);
    const capture::SkinModel model = capture::SkinModel::Learn(frame.bgr, face);
    const capture::FaceMask mask = capture::SegmentFace(frame.bgr, model, {}, face);
    ASSERT_TRUE(mask.face_present);
    // Contains the face box up to 15% of its size on each side: dlib's box reaches over hair or
    // background at the temples of a turned head and below the chin.
    const int tol_x = face.width * 15 / 100, tol_y = face.height * 15 / 100;
    EXPECT_LE(mask.box.x, face.x + tol_x);
    EXPECT_LE(mask.box.y, face.y + tol_y);
    EXPECT_GE(mask.box.x + mask.box.width, face.x + face.width - tol_x);
    EXPECT_GE(mask.box.y + mask.box.height, face.y + face.height - tol_y);
    // Most of the face box is face, and the inner features (brows, eyes, nose, mouth: the holes
    // the segmentation fills) lie inside the mask.
    EXPECT_GT(cv::countNonZero(mask.mask(face)), 0.7 * face.area());
    int inside = 0, total = 0;
    for (int i = lm::FromIbug68(17).value(); i < lm::kNumPoints; ++i) {
      const cv::Point p(static_cast<int>(d->shape_in_image[i].x()), static_cast<int>(d->shape_in_image[i].y()));
      if (!cv::Rect(0, 0, mask.mask.cols, mask.mask.rows).contains(p)) continue;
      ++total;
      inside += mask.mask.at<unsigned char>(p) ? 1 : 0;
    }
    EXPECT_GE(inside, 0.9 * total) << inside << " of " << total << " inner points inside the mask";
  }
}

// As a tracker uses it: the model learned once in frame 0, each frame segmented near the previous
// frame's mask box. The face stays found, the mask keeps covering the face dlib finds, and the box
// does not grow over the frames.
TEST(FaceSegmentationOnRealFrames, ChainedOverConsecutiveFrames) {
  EXPCAP_REQUIRE_SHARED_DATA("videos");
  for (const char* clip : {"cap13_edit2.mp4", "lp_d3.mp4"}) {
    SCOPED_TRACE(clip);
    auto reader = capture::VideoReader::Open(expcap::testing::SharedDataDir() / "videos" / clip);
    capture::Frame f;
    ASSERT_TRUE(reader->Read(&f));
    const auto first = SharedDetector().DetectLargest(f.bgr);
    ASSERT_TRUE(first.has_value());
    const cv::Rect face0 = first->box & cv::Rect(0, 0, f.bgr.cols, f.bgr.rows);
    const capture::SkinModel model = capture::SkinModel::Learn(f.bgr, face0);
    std::optional<cv::Rect> previous = face0;
    int first_area = 0;
    for (int k = 0; k < 60; ++k) {
      if (k > 0) {
        ASSERT_TRUE(reader->Read(&f));
      }
      const capture::FaceMask mask = capture::SegmentFace(f.bgr, model, {}, previous);
      ASSERT_TRUE(mask.face_present) << "frame " << k;
      if (k == 0) first_area = mask.box.area();
      EXPECT_LT(mask.box.area(), 1.5 * first_area) << "frame " << k;
      previous = mask.box;
      if (k % 20 == 19) {
        const auto d = SharedDetector().DetectLargest(f.bgr);
        ASSERT_TRUE(d.has_value());
        const Eigen::Vector2d nose = d->shape_in_image[lm::kNoseBottom];
        EXPECT_EQ(mask.mask.at<unsigned char>(cv::Point(static_cast<int>(nose.x()), static_cast<int>(nose.y()))), 255);
        EXPECT_GT(cv::countNonZero(mask.mask(d->box & cv::Rect(0, 0, f.bgr.cols, f.bgr.rows))), 0.7 * d->box.area());
      }
    }
  }
}

}  // namespace
}  // namespace expcap::tracking
