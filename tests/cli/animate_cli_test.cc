// `expcap animate` and `expcap caricature-video` end to end on a generated clip (exact truth):
// outputs, the own-motion reproduction through the files, and one-line errors on bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "expcap/capture/video_reader.h"
#include "expcap/capture/video_writer.h"
#include "expcap/landmarks/formats.h"
#include "expcap/normalize/motion.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;

std::string Expcap() { return std::string(EXPCAP_TEST_BINARY) + " --quiet"; }
std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

int CountFrames(const fs::path& video) {
  auto reader = capture::VideoReader::Open(video);
  capture::Frame f;
  int n = 0;
  while (reader->Read(&f)) ++n;
  return n;
}

class AnimateCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<testing::TempDir>();
    samples::ClipOptions o;
    o.expression = samples::Expression::kHappiness;
    o.width = 320;
    o.height = 240;
    o.iod_px = 70;
    o.frames = 30;
    clip_ = samples::WriteClip(samples::MakePerson(0, 42, 70.0), o, dir_->path(), "clip");
    const auto r = RunCommand(Expcap() + " normalize " + Q(clip_.truth_json) + " -o " +
                              Q(dir_->path() / "motion.json"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() { dir_.reset(); }
  static fs::path Dir() { return dir_->path(); }
  static fs::path Motion() { return Dir() / "motion.json"; }

  static std::unique_ptr<testing::TempDir> dir_;
  static samples::WrittenClip clip_;
};
std::unique_ptr<testing::TempDir> AnimateCli::dir_;
samples::WrittenClip AnimateCli::clip_;

TEST_F(AnimateCli, OwnMotionOnAnUnexaggeratedCaricatureIsTheRecording) {
  // Intensities 1: the caricature is the face itself; gain 1: the animation is the person's
  // normalised track mapped back through the neutral frame's transform (head motion 0). That is
  // not quite the recording: the triangle's nose bottom moves a little in a smile, so each
  // recorded frame's own canonical frame differs from the neutral one (the brows seem to move).
  const fs::path out = Dir() / "own.mp4", csv = Dir() / "own.csv", sheet = Dir() / "own.png";
  const auto r = RunCommand(Expcap() + " animate " + Q(clip_.truth_csv) + " --shape 1 --arrangement 1" +
                            " --motion " + Q(Motion()) + " --hair " + Q(clip_.video) + " --size 256" +
                            " -o " + Q(out) + " --csv " + Q(csv) + " --sheet " + Q(sheet));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(CountFrames(out), 30);
  const auto truth = landmarks::ReadTrackCsv(clip_.truth_csv);
  const auto animated = landmarks::ReadTrackCsv(csv);
  const normalize::Motion motion = normalize::ReadMotionJson(Motion());
  ASSERT_EQ(animated.frames.size(), truth.frames.size());
  ASSERT_EQ(motion.num_frames(), static_cast<int>(truth.frames.size()));
  const double iod = truth.frames[0].shape.InterOcularDistance();
  const landmarks::Affine2d image_from_canonical =
      landmarks::Inverse(motion.frames[static_cast<size_t>(motion.neutral_index)].canonical_from_image);
  for (size_t k = 0; k < truth.frames.size(); ++k) {
    const landmarks::Shape mapped_back =
        landmarks::Apply(image_from_canonical, motion.ShapeInCanonical(static_cast<int>(k)));
    double worst = 0, worst_truth = 0;
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      worst = std::max(worst, (animated.frames[k].shape[i] - mapped_back[i]).norm());
      worst_truth = std::max(worst_truth, (animated.frames[k].shape[i] - truth.frames[k].shape[i]).norm());
    }
    EXPECT_LT(worst / iod, 1e-6) << "frame " << k;
    EXPECT_LT(worst_truth / iod, 0.01) << "frame " << k;  // the nose-bottom effect above
  }
  const cv::Mat page = cv::imread(sheet.string());
  ASSERT_FALSE(page.empty());
  EXPECT_GT(page.cols, page.rows);  // four frames in a row
}

TEST_F(AnimateCli, CaricatureToGifAndFolder) {
  const fs::path gif = Dir() / "c.gif", folder = Dir() / "frames";
  auto r = RunCommand(Expcap() + " animate " + Q(clip_.truth_csv) + " --motion " + Q(Motion()) +
                      " --extrapolate 0.5 --size 128 -o " + Q(gif));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const int frames = CountFrames(gif);
  EXPECT_GT(frames, 2);
  r = RunCommand(Expcap() + " animate " + Q(clip_.truth_csv) + " --motion " + Q(Motion()) +
                 " --extrapolate 0.5 --size 128 -o " + Q(folder.string() + "/"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  int pngs = 0;
  for (const auto& e : fs::directory_iterator(folder)) pngs += e.path().extension() == ".png";
  EXPECT_EQ(pngs, frames);
}

TEST_F(AnimateCli, FrameChoosesTheFaceOfATrack) {
  // Intensity 1 and the motion's first frame (no displacement): the animation starts on the face
  // of the chosen track frame itself.
  const fs::path csv = Dir() / "frame12.csv";
  const auto r = RunCommand(Expcap() + " animate " + Q(clip_.truth_csv) + " --frame 12 --shape 1 --arrangement 1" +
                            " --motion " + Q(Motion()) + " --size 64 -o " + Q(Dir() / "frame12.gif") + " --csv " + Q(csv));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto truth = landmarks::ReadTrackCsv(clip_.truth_csv);
  const landmarks::Shape first = landmarks::ReadTrackCsv(csv).frames.front().shape;
  double worst = 0;
  for (int i = 0; i < landmarks::kNumPoints; ++i) worst = std::max(worst, (first[i] - truth.frames[12].shape[i]).norm());
  EXPECT_LT(worst / truth.frames[12].shape.InterOcularDistance(), 1e-9);
}

TEST_F(AnimateCli, BadInputIsOneLineAndNonZero) {
  const std::string face = Q(clip_.truth_csv);
  for (const std::string& args :
       {" animate " + face + " -o " + Q(Dir() / "x.mp4"),  // neither --db nor --motion
        " animate " + face + " --motion " + Q(Motion()) + " -o " + Q(Dir() / "x.png"),
        " animate " + face + " --motion " + Q(Motion()) + " -o " + face,
        " animate " + face + " --db " + Q(Dir() / "none.sqlite") + " --expression smile -o " +
            Q(Dir() / "x.mp4"),
        " animate " + face + " --motion " + Q(Motion()) + " --gain -2 -o " + Q(Dir() / "x.mp4"),
        " animate " + face + " --motion " + Q(Motion()) + " --frame 999 -o " + Q(Dir() / "x.mp4"),
        " animate " + Q(Dir() / "missing.pts") + " --motion " + Q(Motion()) + " -o " + Q(Dir() / "x.mp4"),
        " caricature-video " + Q(Dir() / "missing.mp4") + " -o " + Q(Dir() / "x.mp4"),
        " caricature-video " + Q(clip_.video) + " -o " + Q(clip_.video)}) {
    const auto r = RunCommand(Expcap() + args);
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_EQ(r.err.find("expcap: error: "), 0u) << args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
  }
  EXPECT_FALSE(fs::exists(Dir() / "x.mp4"));
}

TEST_F(AnimateCli, CaricatureVideoPutsTheCaricatureBesideTheInput) {
  const fs::path out = Dir() / "cv.mp4", csv = Dir() / "cv.csv";
  const auto r = RunCommand(Expcap() + " caricature-video " + Q(clip_.video) + " --init " +
                            Q(clip_.truth_csv) + " -o " + Q(out) + " --csv " + Q(csv));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto reader = capture::VideoReader::Open(out);
  EXPECT_EQ(reader->info().width, 320 + 240);  // the input, then a square drawing as tall
  EXPECT_EQ(reader->info().height, 240);
  EXPECT_EQ(CountFrames(out), 30);
  EXPECT_EQ(landmarks::ReadTrackCsv(csv).frames.size(), 30u);
}

TEST_F(AnimateCli, CaricatureVideoShowsTheInputWithoutItsBlackBars) {
  // The clip letterboxed as lp_d0 is (black rows at the bottom, here 24 of 264): the input beside
  // the drawing is the picture alone, scaled to the drawing's height, with no black band.
  const fs::path boxed = Dir() / "boxed.mp4", out = Dir() / "boxed_cv.mp4";
  {
    auto reader = capture::VideoReader::Open(clip_.video);
    auto writer = capture::VideoWriter::Open(boxed, 320, 264);
    capture::Frame f;
    while (reader->Read(&f)) {
      cv::Mat padded(264, 320, CV_8UC3, cv::Scalar::all(0));
      f.bgr.copyTo(padded(cv::Rect(0, 0, 320, 240)));
      writer->Write(padded);
    }
    writer->Close();
  }
  const auto r = RunCommand(Expcap() + " caricature-video " + Q(boxed) + " --init " +
                            Q(clip_.truth_csv) + " -o " + Q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto reader = capture::VideoReader::Open(out);
  // The picture (320 x 240) scaled to the page height 264: 352 wide, then the 264 x 264 drawing.
  EXPECT_EQ(reader->info().width, 352 + 264);
  EXPECT_EQ(reader->info().height, 264);
  capture::Frame f;
  ASSERT_TRUE(reader->Read(&f));
  // Every row of the input panel shows the generated picture (its background is pale): no row
  // is black.
  const cv::Mat panel = f.bgr(cv::Rect(0, 0, 352, 264));
  for (int y = 0; y < panel.rows; ++y) {
    EXPECT_GT(cv::mean(panel.row(y))[1], 60.0) << "row " << y << " of the input panel is dark";
  }
}

}  // namespace
}  // namespace expcap
