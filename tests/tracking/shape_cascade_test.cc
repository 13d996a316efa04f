// expcap's evaluation of dlib's regression-tree cascade (tracking/shape_cascade.h) against dlib's
// own shape_predictor on the same model file: the same points before rounding (generated faces
// always; real clip frames when shared/data is present), from dlib's file and from the compiled
// form the build writes; the parsers' errors on damaged files.
#include "expcap/tracking/shape_cascade.h"

#include <cstdlib>
#include <filesystem>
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

std::string ReadAll(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// The compiled form (what the build writes, shape_cascade.h) holds the parsed cascade exactly:
// the same bytes again when written back, the same fits bit for bit, the source's stamp.
TEST(ShapeCascade, CompiledFormGivesTheSameFits) {
  const ShapeCascade parsed = ShapeCascade::Parse(ReadAll(DefaultDlibModelPath()), "model");
  const ShapeCascade::SourceStamp stamp = ShapeCascade::StampOf(DefaultDlibModelPath());
  const std::string bytes = parsed.Compiled(stamp);
  ShapeCascade::SourceStamp read_stamp;
  const ShapeCascade compiled = ShapeCascade::ParseCompiled(bytes, "compiled", &read_stamp);
  EXPECT_EQ(read_stamp.size, stamp.size);
  EXPECT_EQ(read_stamp.mtime_ns, stamp.mtime_ns);
  EXPECT_EQ(compiled.num_levels(), 15);
  EXPECT_TRUE(compiled.Compiled(stamp) == bytes);
  for (const auto& [bgr, box] : Faces()) {
    EXPECT_EQ(compiled.Fit(bgr, box), parsed.Fit(bgr, box));
  }
  // Load (served by the build's compiled file when it is there) fits the same.
  const auto loaded = ShapeCascade::Load(DefaultDlibModelPath());
  const auto faces = Faces();
  EXPECT_EQ(loaded->Fit(faces[0].first, faces[0].second), parsed.Fit(faces[0].first, faces[0].second));
}

// Load takes a compiled file from the data path only when it was made from that very model
// (size and modification time); any other is ignored, and so is a damaged one.
TEST(ShapeCascade, CompiledFileIsUsedOnlyForItsOwnModel) {
  expcap::testing::TempDir dir;
  std::filesystem::create_directories(dir / "data");
  const ShapeCascade small =
      ShapeCascade::Parse(ReadAll(DefaultDlibModelPath()), "model").Truncated(1, 3);
  for (const char* name : {"mine", "other", "damaged"}) {
    std::filesystem::copy_file(DefaultDlibModelPath(), dir / (std::string(name) + ".dat"));
  }
  ShapeCascade::SourceStamp stale = ShapeCascade::StampOf(dir / "other.dat");
  stale.mtime_ns += 1;
  std::ofstream(dir / "data" / "mine.cascade", std::ios::binary)
      << small.Compiled(ShapeCascade::StampOf(dir / "mine.dat"));
  std::ofstream(dir / "data" / "other.cascade", std::ios::binary) << small.Compiled(stale);
  std::ofstream(dir / "data" / "damaged.cascade", std::ios::binary)
      << small.Compiled(ShapeCascade::StampOf(dir / "damaged.dat")).substr(0, 500);
  ::setenv("EXPCAP_DATA_DIR", (dir / "data").c_str(), 1);
  const auto mine = ShapeCascade::Load(dir / "mine.dat");
  EXPECT_EQ(mine->num_levels(), 1);
  // Its leaves read where the file is mapped: the same fits as the cascade it was written from.
  for (const auto& [bgr, box] : Faces()) EXPECT_EQ(mine->Fit(bgr, box), small.Fit(bgr, box));
  EXPECT_EQ(ShapeCascade::Load(dir / "other.dat")->num_levels(), 15);
  EXPECT_EQ(ShapeCascade::Load(dir / "damaged.dat")->num_levels(), 15);
  ::unsetenv("EXPCAP_DATA_DIR");
}

// Every truncation of a compiled file and bytes changed in its header and arrays: a one-line
// Error naming the file, or (a changed leaf value) a cascade that fits without crashing.
TEST(ShapeCascade, DamagedCompiledFilesAreOneLineErrors) {
  const std::string bytes = ShapeCascade::Parse(ReadAll(DefaultDlibModelPath()), "model")
                                .Truncated(2, 2)
                                .Compiled({});
  const cv::Mat img(64, 64, CV_8UC1, cv::Scalar::all(90));
  const auto expect_one_line = [](const std::string& b) {
    try {
      ShapeCascade::ParseCompiled(b, "broken.cascade");
      return false;
    } catch (const Error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("broken.cascade"), std::string::npos) << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
      return true;
    }
  };
  for (size_t n = 0; n < bytes.size(); n += 7) EXPECT_TRUE(expect_one_line(bytes.substr(0, n)));
  EXPECT_TRUE(expect_one_line(bytes + "x"));
  int accepted = 0;
  for (size_t i = 0; i < bytes.size(); i += 5) {
    std::string b = bytes;
    b[i] = static_cast<char>(b[i] ^ 0x5A);
    if (!expect_one_line(b)) {
      ++accepted;
      EXPECT_EQ(ShapeCascade::ParseCompiled(b, "x").Fit(img, cv::Rect(8, 8, 40, 40)).size(), 68u);
    }
  }
  EXPECT_GT(accepted, 0);  // leaf values are any 16-bit numbers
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
