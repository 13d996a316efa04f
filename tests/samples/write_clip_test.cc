// Written clips read back consistently: the video decodes to as many frames as the truth has
// rows, at the truth's timestamps and size, close to the in-memory frames; the truth files
// agree with the generator; and `expcap synth` writes clips plus a manifest, refusing bad input.
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "expcap/base/error.h"
#include "expcap/capture/video_reader.h"
#include "expcap/landmarks/formats.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap::samples {
namespace {

ClipOptions SmallClip() {
  ClipOptions o;
  o.expression = Expression::kSurprise;
  o.width = 320;
  o.height = 240;
  o.iod_px = 60;
  o.frames = 20;
  o.fps = 20;
  o.head = {5, 3, 0.02, 1.0};
  o.noise_sigma = 1.5;
  o.crf = 12;
  return o;
}

TEST(WriteClip, VideoAndTruthReadBackConsistently) {
  testing::TempDir tmp;
  const Person person = MakePerson(2, 77, 60.0);
  const ClipOptions o = SmallClip();
  int64_t last_done = -1, last_total = -1;
  const WrittenClip clip = WriteClip(person, o, tmp / "clips", "p02_surprise",
                                     [&](int64_t d, int64_t t) { last_done = d, last_total = t; });
  EXPECT_EQ(last_done, o.frames);
  EXPECT_EQ(last_total, o.frames);
  EXPECT_EQ(clip.frames, o.frames);
  ASSERT_TRUE(std::filesystem::exists(clip.video));

  const landmarks::ShapeSequence csv = landmarks::ReadTrackCsv(clip.truth_csv);
  const landmarks::ShapeSequence json = landmarks::ReadSequenceJson(clip.truth_json);
  ASSERT_EQ(static_cast<int>(csv.frames.size()), o.frames);
  ASSERT_EQ(static_cast<int>(json.frames.size()), o.frames);
  EXPECT_EQ(json.meta.fps, o.fps);
  EXPECT_EQ(json.meta.width, o.width);
  EXPECT_EQ(json.meta.height, o.height);
  EXPECT_EQ(json.meta.generator, "expcap synth");
  EXPECT_EQ(json.meta.source, "p02_surprise.mp4");
  const nlohmann::json settings = nlohmann::json::parse(json.meta.settings_json);
  EXPECT_EQ(settings["expression"], "surprise");
  EXPECT_EQ(settings["person"]["id"], 2);
  EXPECT_EQ(settings["person"]["seed"], 77);
  EXPECT_EQ(settings["seed"], o.seed);

  const ClipGenerator gen(person, o);
  auto reader = capture::VideoReader::Open(clip.video);
  EXPECT_EQ(reader->info().width, o.width);
  EXPECT_EQ(reader->info().height, o.height);
  capture::Frame frame;
  int k = 0;
  while (reader->Read(&frame)) {
    ASSERT_LT(k, o.frames);
    const auto& row = csv.frames[static_cast<size_t>(k)];
    EXPECT_EQ(row.frame_index, k);
    EXPECT_NEAR(row.timestamp_s, frame.timestamp_s, 1e-6) << k;
    EXPECT_NEAR(json.frames[static_cast<size_t>(k)].timestamp_s, frame.timestamp_s, 1e-6) << k;
    const landmarks::Shape truth = gen.TruthInImage(k);
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      EXPECT_NEAR((row.shape[i] - truth[i]).norm(), 0.0, 1e-4);
      EXPECT_NEAR((json.frames[static_cast<size_t>(k)].shape[i] - truth[i]).norm(), 0.0, 1e-4);
    }
    // The decoded picture is the rendered one up to compression (crf 12).
    const double psnr = cv::PSNR(frame.bgr, gen.RenderFrame(k));
    EXPECT_GT(psnr, 30.0) << k;
    ++k;
  }
  EXPECT_EQ(k, o.frames);
}

TEST(WriteClip, RefusesBadInputWithoutWriting) {
  testing::TempDir tmp;
  ClipOptions o = SmallClip();
  o.width = 321;
  EXPECT_THROW(WriteClip(MakePerson(0, 1, 60.0), o, tmp.path(), "x"), Error);
  EXPECT_FALSE(std::filesystem::exists(tmp / "x.mp4"));
  EXPECT_THROW(WriteClip(MakePerson(0, 1, 60.0), SmallClip(), tmp.path(), "a/b"), Error);
}

TEST(SynthCli, WritesClipsAndManifest) {
  const auto bin = testing::ExpcapBinary();
  if (bin.empty()) GTEST_SKIP() << "EXPCAP_BIN not set";
  testing::TempDir tmp;
  const auto out = tmp / "synth";
  const testing::CommandResult r = testing::RunCommand(
      bin.string() + " -q synth -o " + out.string() +
      " --people 2 --expressions surprise,happiness --frames 8 --width 320 --height 240 --iod 60"
      " --seed 5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(out / "manifest.json");
  const nlohmann::json m = nlohmann::json::parse(in);
  ASSERT_EQ(m["clips"].size(), 4u);
  EXPECT_EQ(m["people"].size(), 2u);
  for (const auto& c : m["clips"]) {
    EXPECT_TRUE(std::filesystem::exists(out / c["video"].get<std::string>()));
    const auto seq = landmarks::ReadTrackCsv(out / c["truth_csv"].get<std::string>());
    EXPECT_EQ(static_cast<int>(seq.frames.size()), c["frames"].get<int>());
    EXPECT_EQ(c["frames"].get<int>(), 8);
  }
  EXPECT_EQ(m["clips"][0]["expression"], "surprise");
  EXPECT_EQ(m["clips"][1]["expression"], "happiness");
  // Same seed, same clips.
  const auto out2 = tmp / "synth2";
  ASSERT_EQ(testing::RunCommand(bin.string() + " -q synth -o " + out2.string() +
                                " --people 1 --expressions surprise --frames 8 --width 320"
                                " --height 240 --iod 60 --seed 5")
                .exit_code,
            0);
  const auto a = landmarks::ReadTrackCsv(out / "p00_surprise.truth.csv");
  const auto b = landmarks::ReadTrackCsv(out2 / "p00_surprise.truth.csv");
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (size_t k = 0; k < a.frames.size(); ++k) {
    for (int i = 0; i < landmarks::kNumPoints; ++i) EXPECT_EQ(a.frames[k].shape[i], b.frames[k].shape[i]);
  }
}

TEST(SynthCli, BadArgumentsGiveOneLineErrors) {
  const auto bin = testing::ExpcapBinary();
  if (bin.empty()) GTEST_SKIP() << "EXPCAP_BIN not set";
  testing::TempDir tmp;
  const std::string base = bin.string() + " -q synth -o " + (tmp / "o").string();
  for (const std::string& extra :
       {std::string(" --expressions joy"), std::string(" --width 333"),
        std::string(" --people 0"), std::string(" --noise -1"), std::string(" --fps nan")}) {
    const testing::CommandResult r = testing::RunCommand(base + extra + " --frames 2");
    EXPECT_NE(r.exit_code, 0) << extra;
    EXPECT_NE(r.err.find("error"), std::string::npos) << extra << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(tmp / "o" / "manifest.json")) << extra;
  }
  const testing::CommandResult r = testing::RunCommand(base + " --expressions joy");
  EXPECT_NE(r.err.find("joy"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace expcap::samples
