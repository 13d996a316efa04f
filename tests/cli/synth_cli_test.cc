// `expcap synth --photo`: clips of a photographed face with exact truth, and one-line errors for
// bad photos and points (nothing written then).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "expcap/landmarks/formats.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::RunCommand;
using testing::TempDir;

std::string Expcap() { return std::string(EXPCAP_TEST_BINARY) + " --quiet"; }
std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

// A drawn person's still frame as the photo, with its exact points.
struct Photo {
  fs::path image, points;
  landmarks::Shape shape;
};
Photo WritePhoto(const TempDir& dir) {
  samples::ClipOptions o;
  o.expression = samples::Expression::kNeutral;
  o.frames = 1;
  o.iod_px = 90;
  const samples::ClipGenerator drawn(samples::MakePerson(2, 5), o);
  Photo p{dir / "face.png", dir / "face.pts", {}};
  const cv::Mat bgr = drawn.RenderFrame(0, &p.shape);
  EXPECT_TRUE(cv::imwrite(p.image.string(), bgr));
  landmarks::WritePts(p.shape, p.points);
  return p;
}

TEST(SynthCli, PhotoClipHasThePhotosShapeAtFrameZero) {
  TempDir dir;
  const Photo photo = WritePhoto(dir);
  const fs::path out = dir / "clips";
  const auto r = RunCommand(Expcap() + " synth -o " + Q(out) + " --photo " + Q(photo.image) +
                            " --photo-points " + Q(photo.points) +
                            " --expressions neutral --frames 6 --head-motion 0 --iod 120");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(out / "manifest.json");
  const nlohmann::json manifest = nlohmann::json::parse(in);
  ASSERT_EQ(manifest["clips"].size(), 1u);
  EXPECT_EQ(manifest["people"][0]["photo"], photo.image.string());
  // Frame 0's truth is the photo's shape, turned upright and scaled to the clip's IOD (120).
  const landmarks::Shape t0 = landmarks::ReadFirstShape(out / "p00_neutral.truth.csv");
  EXPECT_NEAR(t0.InterOcularDistance(), 120.0, 1e-3);
  const double s = 120.0 / photo.shape.InterOcularDistance();
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    for (int j = 0; j < i; j += 7) {
      EXPECT_NEAR((t0[i] - t0[j]).norm(), s * (photo.shape[i] - photo.shape[j]).norm(), 1e-3);
    }
  }
}

// A video as the photo: its first frame, with a track's first frame as its points.
TEST(SynthCli, VideoFirstFrameAsThePhoto) {
  TempDir dir;
  const auto made = RunCommand(Expcap() + " synth -o " + Q(dir / "drawn") +
                               " --people 1 --expressions neutral --frames 3 --iod 90");
  ASSERT_EQ(made.exit_code, 0) << made.err;
  const fs::path video = dir / "drawn" / "p00_neutral.mp4";
  const fs::path points = dir / "drawn" / "p00_neutral.truth.csv";
  const fs::path out = dir / "clips";
  const auto r = RunCommand(Expcap() + " synth -o " + Q(out) + " --photo " + Q(video) +
                            " --photo-points " + Q(points) +
                            " --expressions neutral --frames 4 --head-motion 0 --iod 110");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const landmarks::Shape photo = landmarks::ReadFirstShape(points);
  const landmarks::Shape t0 = landmarks::ReadFirstShape(out / "p00_neutral.truth.csv");
  const double s = 110.0 / photo.InterOcularDistance();
  for (int i = 1; i < landmarks::kNumPoints; ++i) {
    EXPECT_NEAR((t0[i] - t0[0]).norm(), s * (photo[i] - photo[0]).norm(), 1e-3) << i;
  }
  // Neither an image nor a video: one line, nothing written.
  const fs::path text = dir / "notes.txt";
  std::ofstream(text) << "hello";
  const auto bad = RunCommand(Expcap() + " synth -o " + Q(dir / "none") + " --photo " + Q(text));
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_THAT(bad.err, HasSubstr("neither an image OpenCV can read nor a video"));
  EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
  EXPECT_FALSE(fs::exists(dir / "none"));
}

TEST(SynthCli, BadPhotosAndPointsFailWithOneLineAndWriteNothing) {
  TempDir dir;
  const Photo photo = WritePhoto(dir);
  const fs::path out = dir / "clips";
  const auto expect_error = [&](const std::string& args, const std::string& message) {
    const auto r = RunCommand(Expcap() + " synth -o " + Q(out) + " --frames 4 " + args);
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_THAT(r.err, HasSubstr(message)) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out)) << args;
  };
  // One points file for two photos.
  expect_error("--photo " + Q(photo.image) + " --photo " + Q(photo.image) + " --photo-points " +
                   Q(photo.points),
               "1 --photo-points for 2 --photo");
  // Not an image.
  const fs::path junk = dir / "junk.png";
  std::ofstream(junk) << "not a png";
  expect_error("--photo " + Q(junk) + " --photo-points " + Q(photo.points),
               "neither an image OpenCV can read nor a video");
  // A points file with the wrong count.
  const fs::path few = dir / "few.pts";
  std::ofstream(few) << "version: 1\nn_points: 3\n{\n1 2\n3 4\n5 6\n}\n";
  expect_error("--photo " + Q(photo.image) + " --photo-points " + Q(few), "few.pts");
  // Points outside the photo (the photo's shape moved off it).
  landmarks::Shape off = photo.shape;
  for (int i = 0; i < landmarks::kNumPoints; ++i) off[i].x() += 5000;
  const fs::path off_pts = dir / "off.pts";
  landmarks::WritePts(off, off_pts);
  expect_error("--photo " + Q(photo.image) + " --photo-points " + Q(off_pts), "outside the photo");
  // One person a photo: --people does not go with --photo.
  expect_error("--people 2 --photo " + Q(photo.image) + " --photo-points " + Q(photo.points),
               "--people excludes --photo");
  // No face for the detector to find.
  const fs::path blank = dir / "blank.png";
  cv::imwrite(blank.string(), cv::Mat(240, 320, CV_8UC3, cv::Scalar(128, 128, 128)));
  expect_error("--photo " + Q(blank), "no face found");
}

}  // namespace
}  // namespace expcap
