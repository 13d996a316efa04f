// `expcap track` end to end: outputs and exit codes on a generated clip (exact ground truth),
// and every kind of bad input the issue lists: missing video, video without a face, points file
// with the wrong count or points outside the frame, unknown options, a truncated video, and a
// face that leaves the frame and comes back.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "expcap/capture/video_writer.h"
#include "expcap/landmarks/compare.h"
#include "expcap/landmarks/formats.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;

std::string Expcap() { return std::string(EXPCAP_TEST_BINARY) + " --quiet"; }
std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

class TrackCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<testing::TempDir>();
    samples::ClipOptions o;
    o.expression = samples::Expression::kHappiness;
    o.width = 320;
    o.height = 240;
    o.iod_px = 70;
    o.frames = 40;
    o.head.translation_px = 8;
    o.head.rotation_deg = 3;
    o.noise_sigma = 1.5;
    clip_ = samples::WriteClip(samples::MakePerson(0, 42, 70.0), o, dir_->path(), "clip");
  }
  static void TearDownTestSuite() { dir_.reset(); }
  static fs::path Dir() { return dir_->path(); }

  static std::unique_ptr<testing::TempDir> dir_;
  static samples::WrittenClip clip_;
};
std::unique_ptr<testing::TempDir> TrackCli::dir_;
samples::WrittenClip TrackCli::clip_;

TEST_F(TrackCli, WritesJsonCsvOverlayCloseToTruth) {
  const fs::path json = Dir() / "t.json", csv = Dir() / "t.csv", overlay = Dir() / "o.mp4";
  // Re-anchoring on dlib is off: on generated faces dlib is less exact than the block matcher.
  const auto r = RunCommand(Expcap() + " track " + Q(clip_.video) + " --init " + Q(clip_.truth_csv) +
                            " -o " + Q(json) + " --csv " + Q(csv) + " --overlay " + Q(overlay) +
                            " --refit-every 0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const landmarks::ShapeSequence track = landmarks::ReadSequenceJson(json);
  ASSERT_EQ(track.frames.size(), 40u);
  for (const auto& f : track.frames) {
    EXPECT_TRUE(f.success);
    ASSERT_TRUE(f.stabilized_from_image.has_value());
    EXPECT_EQ(f.point_confidence.size(), static_cast<size_t>(landmarks::kNumPoints));
  }
  EXPECT_EQ(track.meta.width, 320);
  EXPECT_NE(track.meta.settings_json.find("\"block\""), std::string::npos);
  const landmarks::CompareResult cmp =
      landmarks::CompareSequences(track, landmarks::ReadSequenceJson(clip_.truth_json));
  std::printf("generated clip, --init truth: mean NME %.3f %%, worst %.3f %%\n",
              100 * cmp.mean_nme, 100 * cmp.worst_nme);
  EXPECT_LT(cmp.mean_nme, 0.015);  // compressed (crf 18) 320x240 clip
  EXPECT_LT(cmp.worst_nme, 0.05);
  // The CSV has the point-scheme header and one row a frame.
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("frame,timestamp,confidence,success,x_0,", 0), 0u);
  EXPECT_EQ(landmarks::ReadTrackCsv(csv).frames.size(), 40u);
  // The overlay is a real video of the same length.
  const auto probe = RunCommand(Expcap() + " probe --count --json " + Q(overlay));
  ASSERT_EQ(probe.exit_code, 0) << probe.err;
  EXPECT_NE(probe.out.find("\"decoded_frames\": 40"), std::string::npos) << probe.out;
}

TEST_F(TrackCli, InitAutoFindsTheGeneratedFace) {
  const fs::path json = Dir() / "auto.json";
  const auto r = RunCommand(Expcap() + " track " + Q(clip_.video) + " --init auto -o " + Q(json));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const landmarks::CompareResult cmp = landmarks::CompareSequences(
      landmarks::ReadSequenceJson(json), landmarks::ReadSequenceJson(clip_.truth_json));
  std::printf("generated clip, --init auto: mean NME %.3f %%\n", 100 * cmp.mean_nme);
  // Started from dlib's points: the track inherits dlib's first-frame error (a few % of the IOD).
  EXPECT_LT(cmp.mean_nme, 0.08);
  EXPECT_EQ(cmp.track_failures, 0);
}

// A generated clip's truth is the skin under each point: told so (--given-points skin), the
// track keeps the blocks where they look as given and is closer to the truth than with the
// points taken for features (the default, right for real faces: tracking/README.md).
TEST_F(TrackCli, GivenSkinPointsFollowTheGeneratedSkin) {
  const fs::path skin = Dir() / "skin.json", features = Dir() / "features.json";
  const std::string base = Expcap() + " track " + Q(clip_.video) + " --init " + Q(clip_.truth_csv);
  const auto a = RunCommand(base + " --given-points skin -o " + Q(skin));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto b = RunCommand(base + " -o " + Q(features));
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const landmarks::ShapeSequence truth = landmarks::ReadSequenceJson(clip_.truth_json);
  const landmarks::ShapeSequence s = landmarks::ReadSequenceJson(skin), f = landmarks::ReadSequenceJson(features);
  const double es = landmarks::CompareSequences(s, truth).mean_nme;
  const double ef = landmarks::CompareSequences(f, truth).mean_nme;
  std::printf("generated clip, --init truth: as skin points mean NME %.3f %%, as features %.3f %%\n",
              100 * es, 100 * ef);
  EXPECT_LT(es, ef);
  EXPECT_LT(es, 0.015);
  EXPECT_NE(s.meta.settings_json.find("\"given_points\":\"skin\""), std::string::npos)
      << s.meta.settings_json;
  EXPECT_NE(f.meta.settings_json.find("\"given_points\":\"features\""), std::string::npos)
      << f.meta.settings_json;
}

TEST_F(TrackCli, DlibBaselineRuns) {
  const fs::path json = Dir() / "dlib.json";
  const auto r = RunCommand(Expcap() + " track " + Q(clip_.video) + " --tracker dlib -o " + Q(json));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(landmarks::ReadSequenceJson(json).frames.size(), 40u);
}

TEST_F(TrackCli, BadInputsGiveOneLineErrors) {
  const fs::path out = Dir() / "bad.json";
  const auto expect_error = [&](const std::string& args, const std::string& needle) {
    const auto r = RunCommand(Expcap() + " track " + args + " -o " + Q(out));
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_NE(r.err.find(needle), std::string::npos) << args << ": " << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out)) << args;
  };
  expect_error(Q(Dir() / "missing.mp4") + " --init auto", "missing.mp4");
  // Wrong point count.
  {
    std::ofstream pts(Dir() / "ten.pts");
    pts << "version: 1\nn_points: 10\n{\n";
    for (int i = 0; i < 10; ++i) pts << 100 + i << " " << 100 << "\n";
    pts << "}\n";
  }
  expect_error(Q(clip_.video) + " --init " + Q(Dir() / "ten.pts"), "ten.pts");
  // A point outside the 320x240 frame.
  {
    landmarks::Shape s = landmarks::ReadFirstShape(clip_.truth_csv);
    s[8] = Eigen::Vector2d(100, 500);
    landmarks::WritePts(s, Dir() / "outside.pts");
  }
  expect_error(Q(clip_.video) + " --init " + Q(Dir() / "outside.pts"), "outside");
  expect_error(Q(clip_.video) + " --init auto --tracker lk", "--tracker");
  expect_error(Q(clip_.video) + " --init auto --block 12", "block");
  expect_error(Q(clip_.video) + " --init auto --given-points skin", "--given-points: only with --init FILE");
  expect_error(Q(clip_.video) + " --init " + Q(clip_.truth_csv) + " --given-points bone",
               "--given-points: unknown kind 'bone'");
  // A video without a face.
  {
    auto w = capture::VideoWriter::Open(Dir() / "noface.mp4", 320, 240);
    cv::Mat frame(240, 320, CV_8UC3);
    for (int k = 0; k < 10; ++k) {
      cv::randu(frame, 0, 255);
      w->Write(frame);
    }
    w->Close();
  }
  expect_error(Q(Dir() / "noface.mp4") + " --init auto", "no face");
}

TEST_F(TrackCli, TruncatedVideoDoesNotCrash) {
  const fs::path cut = Dir() / "cut.mp4";
  {
    std::ifstream in(clip_.video, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(cut, std::ios::binary).write(bytes.data(), static_cast<long>(bytes.size() / 2));
  }
  const fs::path json = Dir() / "cut.json";
  const auto r = RunCommand(Expcap() + " track " + Q(cut) + " --init " + Q(clip_.truth_csv) +
                            " -o " + Q(json));
  // Either a clear error (an MP4 cut before its index) or a shorter track; never a crash.
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.exit_code << " " << r.err;
  if (r.exit_code == 1) {
    EXPECT_NE(r.err.find("expcap: error:"), std::string::npos) << r.err;
  } else {
    EXPECT_LE(landmarks::ReadSequenceJson(json).frames.size(), 40u);
  }
}

TEST_F(TrackCli, CorruptPacketsAreSkippedNotFatal) {
  const fs::path bad = Dir() / "corrupt.mp4";
  {
    std::ifstream in(clip_.video, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    // Scribble over a stretch in the middle of the media data (not the container header/index).
    for (size_t i = bytes.size() * 2 / 5; i < bytes.size() * 2 / 5 + 3000 && i < bytes.size(); ++i) {
      bytes[i] = static_cast<char>(i * 37);
    }
    std::ofstream(bad, std::ios::binary).write(bytes.data(), static_cast<long>(bytes.size()));
  }
  const fs::path json = Dir() / "corrupt.json";
  const auto r = RunCommand(Expcap() + " track " + Q(bad) + " --init " + Q(clip_.truth_csv) +
                            " -o " + Q(json) + " --refit-every 0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const landmarks::ShapeSequence track = landmarks::ReadSequenceJson(json);
  EXPECT_GE(track.frames.size(), 20u);
  // Frames before the damage are tracked as usual.
  for (size_t k = 0; k < 10 && k < track.frames.size(); ++k) EXPECT_TRUE(track.frames[k].success);
}

// The face leaves (frames 15-29 show only the background) and comes back: success=0 while gone,
// success=1 again after (re-detection), no crash.
TEST_F(TrackCli, FaceLeavesAndReturns) {
  samples::ClipOptions o;
  o.width = 320;
  o.height = 240;
  o.iod_px = 70;
  o.frames = 45;
  const samples::ClipGenerator gen(samples::MakePerson(1, 7, 70.0), o);
  const fs::path video = Dir() / "leave.mp4";
  {
    auto w = capture::VideoWriter::Open(video, 320, 240);
    const cv::Mat first = gen.RenderFrame(0);
    // "Background only": the frame's top-left corner, which the face never covers, tiled.
    const cv::Mat corner = first(cv::Rect(0, 0, 40, 40)).clone();
    cv::Mat empty;
    cv::repeat(corner, 6, 8, empty);
    for (int k = 0; k < o.frames; ++k) w->Write(k >= 15 && k < 30 ? empty : gen.RenderFrame(k));
    w->Close();
  }
  landmarks::ShapeSequence truth0;
  truth0.frames.resize(1);
  truth0.frames[0].success = true;
  truth0.frames[0].shape = gen.TruthInImage(0);
  landmarks::WriteSequenceJson(truth0, Dir() / "leave_init.json");
  const fs::path json = Dir() / "leave.json";
  const auto r = RunCommand(Expcap() + " track " + Q(video) + " --init " +
                            Q(Dir() / "leave_init.json") + " -o " + Q(json) + " --refit-every 0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const landmarks::ShapeSequence track = landmarks::ReadSequenceJson(json);
  ASSERT_EQ(track.frames.size(), 45u);
  for (int k = 0; k < 15; ++k) EXPECT_TRUE(track.frames[k].success) << k;
  for (int k = 16; k < 30; ++k) EXPECT_FALSE(track.frames[k].success) << k;
  int back = 0;
  for (int k = 30; k < 45; ++k) {
    if (!track.frames[k].success) continue;
    ++back;
    EXPECT_LT(landmarks::NormalizedMeanError(track.frames[k].shape, gen.TruthInImage(k)), 0.08)
        << k;
  }
  EXPECT_GE(back, 10) << "face not re-acquired after it returned";
}

}  // namespace
}  // namespace expcap
