// expcap's evaluation of dlib's regression-tree cascade (tracking/shape_cascade.h) against dlib's
// own shape_predictor on the same model file: the same points before rounding (generated faces
// always; real clip frames when shared/data is present), and the parser's errors on damaged files.
#include "expcap/tracking/shape_cascade.h"

#include <fstream>
#include <iterator>

#include <dlib/image_processing/shape_predictor.h>
#include <dlib/opencv/cv_image.h>
#include <dlib/serialize.h>
#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "expcap/capture/video_reader.h"
#include "expcap/samples/synthetic.h"
#include "expcap/tracking/face_detector.h"
#include "test_support.h"

namespace expcap::tracking {
namespace {

const dlib::shape_predictor& DlibPredictor() {
  static const dlib::shape_predictor sp = [] {
    dlib::shape_predictor p;
    dlib::deserialize(DefaultDlibModelPath().string()) >> p;
    return p;
  }();
  return sp;
}

std::vector<Eigen::Vector2d> DlibPoints(const cv::Mat& bgr, const cv::Rect& box) {
  const dlib::cv_image<dlib::bgr_pixel> view(bgr);
  const dlib::full_object_detection d =
      DlibPredictor()(view, dlib::rectangle(box.x, box.y, box.x + box.width - 1, box.y + box.height - 1));
  std::vector<Eigen::Vector2d> out;
  for (unsigned long i = 0; i < d.num_parts(); ++i) out.emplace_back(d.part(i).x(), d.part(i).y());
  return out;
}

// Faces with their dlib boxes: generated faces (always) and real frames (with shared/data).
std::vector<std::pair<cv::Mat, cv::Rect>> Faces() {
  std::vector<std::pair<cv::Mat, cv::Rect>> out;
  FaceLandmarkDetector detector;
  for (int p = 0; p < 3; ++p) {
    samples::ClipOptions options;
    options.frames = 30;
    options.head.rotation_deg = 8;
    options.head.translation_px = 20;
    const samples::ClipGenerator gen(samples::MakePerson(p, 900 + static_cast<uint64_t>(p)), options);
    for (int k : {0, 29}) {
      cv::Mat bgr = gen.RenderFrame(k, nullptr);
      if (auto d = detector.DetectLargest(bgr)) out.emplace_back(bgr, d->box);
    }
  }
  const auto dir = expcap::testing::SharedDataDir() / "videos";
  if (!dir.empty() && std::filesystem::is_directory(dir)) {
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      if (e.path().extension() != ".mp4") continue;
      auto reader = capture::VideoReader::Open(e.path());
      capture::Frame f;
      if (reader->Read(&f)) {
        if (auto d = detector.DetectLargest(f.bgr)) out.emplace_back(f.bgr.clone(), d->box);
      }
    }
  }
  return out;
}

TEST(ShapeCascade, SamePointsAsDlibBeforeRounding) {
  const auto model = ShapeCascade::Load(DefaultDlibModelPath());
  ASSERT_EQ(model->num_parts(), 68);
  ASSERT_EQ(model->num_levels(), 15);
  const auto faces = Faces();
  ASSERT_GE(faces.size(), 5u);
  int points = 0, exact = 0;
  double max_diff = 0.0;
  for (const auto& [bgr, box] : faces) {
    const std::vector<Eigen::Vector2d> ours = model->Fit(bgr, box);
    const std::vector<Eigen::Vector2d> theirs = DlibPoints(bgr, box);
    ASSERT_EQ(ours.size(), theirs.size());
    for (size_t i = 0; i < ours.size(); ++i) {
      const Eigen::Vector2d rounded(std::floor(ours[i].x() + 0.5), std::floor(ours[i].y() + 0.5));
      exact += rounded == theirs[i] ? 1 : 0;
      ++points;
      max_diff = std::max(max_diff, (ours[i] - theirs[i]).cwiseAbs().maxCoeff());
    }
  }
  // dlib rounds its float result to the nearest pixel: ours, rounded, is dlib's point, and
  // unrounded within half a pixel of it (the same trees, the same feature pixels).
  EXPECT_EQ(exact, points);
  EXPECT_LE(max_diff, 0.5 + 1e-4);
}

TEST(ShapeCascade, BadInputIsAnError) {
  const auto model = ShapeCascade::Load(DefaultDlibModelPath());
  const cv::Mat img(100, 100, CV_8UC3, cv::Scalar::all(128));
  EXPECT_THROW(model->Fit(cv::Mat(), cv::Rect(20, 20, 60, 60)), Error);
  EXPECT_THROW(model->Fit(cv::Mat::zeros(100, 100, CV_32FC1), cv::Rect(20, 20, 60, 60)), Error);
  EXPECT_THROW(model->Fit(img, cv::Rect(0, 0, 0, 10)), Error);
  // A box partly outside the image reads 0 for the pixels outside (dlib's rule): no crash.
  EXPECT_EQ(model->Fit(img, cv::Rect(-50, -50, 120, 120)).size(), 68u);
}

TEST(ShapeCascade, DamagedFilesAreOneLineErrors) {
  std::ifstream in(DefaultDlibModelPath(), std::ios::binary);
  ASSERT_TRUE(in.good());
  std::string head(200000, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  for (const std::string& bytes : {std::string(), std::string("not a model"), head,
                                   head.substr(0, 1) + std::string(100, '\x7f')}) {
    try {
      ShapeCascade::Parse(bytes, "broken.dat");
      FAIL() << "expected an Error for " << bytes.size() << " bytes";
    } catch (const Error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("broken.dat"), std::string::npos) << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    }
  }
}

TEST(ShapeCascade, DamagedFileNamesItself) {
  // Read through the file buffer (not from memory): the error still names the file.
  expcap::testing::TempDir dir;
  const auto path = dir / "truncated_model.dat";
  {
    std::ifstream in(DefaultDlibModelPath(), std::ios::binary);
    std::string head(3 << 20, '\0');  // 3 MB: more than one buffer's worth
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    std::ofstream(path, std::ios::binary) << head;
  }
  try {
    ShapeCascade::Load(path);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("truncated_model.dat"), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace expcap::tracking
