// A phone-style recording (stored sideways, display-matrix rotation): `expcap track --init auto`
// finds the face and its points come out in the upright frame, against the generator's exact
// truth; `expcap probe` reports the stored rotation and what was applied; --no-autorotate tracks
// the stored frames.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "expcap/capture/video_reader.h"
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

double ProbedRotation(const fs::path& clip) {
  const auto r = RunCommand(Expcap() + " probe --json " + Q(clip));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return nlohmann::json::parse(r.out).at("rotation").get<double>();
}

// Writes `upright_clip`'s frames stored so that the display matrix's counter-clockwise angle
// `ccw_deg` turns them upright again, with that matrix (set by ffmpeg's muxer; the legacy
// "rotate" tag's sign differs between ffmpeg versions, so the tag giving ccw_deg is searched).
fs::path MakeSideways(const fs::path& upright_clip, int ccw_deg, const fs::path& dir) {
  const fs::path stored = dir / ("stored" + std::to_string(ccw_deg) + ".mp4");
  {
    auto reader = capture::VideoReader::Open(upright_clip);
    std::unique_ptr<capture::VideoWriter> writer;
    capture::Frame f;
    while (reader->Read(&f)) {
      cv::Mat s;
      // stored = upright turned by -ccw, so that turning it by +ccw gives the upright frame.
      const int d = ((-ccw_deg % 360) + 360) % 360;
      cv::rotate(f.bgr, s,
                 d == 90    ? cv::ROTATE_90_COUNTERCLOCKWISE
                 : d == 180 ? cv::ROTATE_180
                            : cv::ROTATE_90_CLOCKWISE);
      if (!writer) writer = capture::VideoWriter::Open(stored, s.cols, s.rows);
      writer->Write(s);
    }
    writer->Close();
  }
  for (int tag : {90, 180, 270}) {
    const fs::path out = dir / ("phone" + std::to_string(ccw_deg) + ".mp4");
    const auto r = RunCommand("ffmpeg -loglevel error -y -i " + Q(stored) +
                              " -c copy -metadata:s:v rotate=" + std::to_string(tag) + " " + Q(out));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const int got = static_cast<int>(ProbedRotation(out));
    if ((((got - ccw_deg) % 360) + 360) % 360 == 0) return out;
  }
  ADD_FAILURE() << "ffmpeg stores no tag giving rotation " << ccw_deg;
  return {};
}

class AutorotateCli : public ::testing::TestWithParam<int> {
 protected:
  static void SetUpTestSuite() {
    if (RunCommand("ffmpeg -version").exit_code != 0) return;
    dir_ = std::make_unique<testing::TempDir>();
    samples::ClipOptions o;
    o.expression = samples::Expression::kSurprise;
    o.width = 240;  // upright portrait, as a phone held upright films
    o.height = 320;
    o.iod_px = 60;
    o.frames = 20;
    o.head.translation_px = 4;
    o.head.rotation_deg = 2;
    clip_ = samples::WriteClip(samples::MakePerson(3, 7, 60.0), o, dir_->path(), "upright");
  }
  static void TearDownTestSuite() { dir_.reset(); }
  void SetUp() override {
    if (!dir_) GTEST_SKIP() << "ffmpeg not installed";
  }
  static std::unique_ptr<testing::TempDir> dir_;
  static samples::WrittenClip clip_;
};
std::unique_ptr<testing::TempDir> AutorotateCli::dir_;
samples::WrittenClip AutorotateCli::clip_;

TEST_P(AutorotateCli, TrackAutoFindsTheFaceInTheUprightFrame) {
  const int ccw = GetParam();
  const fs::path phone = MakeSideways(clip_.video, ccw, dir_->path());
  ASSERT_FALSE(phone.empty());

  const auto probe = RunCommand(Expcap() + " probe --json " + Q(phone));
  ASSERT_EQ(probe.exit_code, 0) << probe.err;
  const auto info = nlohmann::json::parse(probe.out);
  EXPECT_EQ(info.at("width").get<int>(), 240);  // upright
  EXPECT_EQ(info.at("height").get<int>(), 320);
  EXPECT_EQ(info.at("autorotation").get<int>(), ((-ccw % 360) + 360) % 360);

  const fs::path json = dir_->path() / ("t" + std::to_string(ccw) + ".json");
  const auto r = RunCommand(Expcap() + " track " + Q(phone) + " --init auto -o " + Q(json));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const landmarks::ShapeSequence track = landmarks::ReadSequenceJson(json);
  EXPECT_EQ(track.meta.width, 240);
  EXPECT_EQ(track.meta.height, 320);
  const landmarks::CompareResult cmp =
      landmarks::CompareSequences(track, landmarks::ReadSequenceJson(clip_.truth_json));
  std::printf("rotation %d deg, --init auto: mean NME %.2f %%, worst %.2f %%\n", ccw,
              100 * cmp.mean_nme, 100 * cmp.worst_nme);
  // dlib's own first-frame error on generated faces is ~3 % (README); far below a wrong frame.
  EXPECT_LT(cmp.mean_nme, 0.08);
  EXPECT_EQ(cmp.frames_compared, 20);
}

TEST_P(AutorotateCli, NoAutorotateTracksTheStoredFrames) {
  const int ccw = GetParam();
  const fs::path phone = MakeSideways(clip_.video, ccw, dir_->path());
  ASSERT_FALSE(phone.empty());
  const auto probe = RunCommand(Expcap() + " probe --json --no-autorotate " + Q(phone));
  ASSERT_EQ(probe.exit_code, 0) << probe.err;
  const auto info = nlohmann::json::parse(probe.out);
  const bool quarter = ccw % 180 != 0;
  EXPECT_EQ(info.at("width").get<int>(), quarter ? 320 : 240);
  EXPECT_EQ(info.at("autorotation").get<int>(), 0);
  EXPECT_EQ(info.at("rotation").get<double>(), ProbedRotation(phone));
  // Tracking the stored frames from the upright truth's points puts them on the wrong pixels:
  // either the tracker gives up or its track has the stored size.
  const fs::path json = dir_->path() / ("s" + std::to_string(ccw) + ".json");
  const auto r = RunCommand(Expcap() + " track --no-autorotate " + Q(phone) + " --init auto -o " +
                            Q(json));
  if (r.exit_code == 0) {
    EXPECT_EQ(landmarks::ReadSequenceJson(json).meta.width, quarter ? 320 : 240);
  } else {
    EXPECT_NE(r.err.find("error"), std::string::npos);
  }
}

INSTANTIATE_TEST_SUITE_P(Degrees, AutorotateCli, ::testing::Values(-90, 90, 180));

}  // namespace
}  // namespace expcap
