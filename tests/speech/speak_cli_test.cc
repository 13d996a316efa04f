// `expcap speak` end to end: a generated face says a sentence; the MP4 has an AAC stream as long as
// the video (within a frame), the cues are contiguous and match the track, and bad input gives a
// one-line error and writes nothing.
#include <cmath>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "expcap/caricature/eigenspace.h"
#include "expcap/landmarks/formats.h"
#include "expcap/landmarks/image_landmarks.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap::speech {
namespace {

using expcap::testing::ExpcapBinary;
using expcap::testing::RunCommand;
using expcap::testing::TempDir;

std::string Q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

std::filesystem::path WriteFace(const TempDir& dir) {
  const auto path = dir / "face.pts";
  landmarks::Shape face = samples::MeanNeutralShape() * 120.0;
  for (int k = 0; k < landmarks::kNumPoints; ++k) face[k] += Eigen::Vector2d(300, 260);
  landmarks::WritePts(face, path);
  return path;
}

std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(SpeakCli, VideoWithSoundCuesTrackAndSheet) {
  if (ExpcapBinary().empty()) GTEST_SKIP() << "expcap binary unknown";
  if (RunCommand("ffprobe -version").exit_code != 0) GTEST_SKIP() << "ffprobe not installed";
  TempDir dir;
  const auto face = WriteFace(dir);
  const auto r = RunCommand(Q(ExpcapBinary()) + " -q speak " + Q(face) +
                            " --text 'こんにちは、パンを食べます。' -o " + Q(dir / "out.mp4") + " --csv " +
                            Q(dir / "out.csv") + " --cues " + Q(dir / "cues.json") + " --sheet " +
                            Q(dir / "sheet.png") + " --fps 25");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("コンニチワ、パンヲタベマス。"), std::string::npos) << r.out;
  const auto probe = RunCommand("ffprobe -v error -show_streams -of json " + Q(dir / "out.mp4"));
  ASSERT_EQ(probe.exit_code, 0);
  const auto streams = nlohmann::json::parse(probe.out)["streams"];
  ASSERT_EQ(streams.size(), 2u);
  double video_s = 0, audio_s = 0;
  for (const auto& s : streams) {
    (s["codec_type"] == "video" ? video_s : audio_s) = std::stod(s["duration"].get<std::string>());
  }
  const auto cues = nlohmann::json::parse(Slurp(dir / "cues.json"));
  const double duration = cues["metadata"]["duration"].get<double>();
  EXPECT_NEAR(video_s, duration, 1e-3);
  EXPECT_NEAR(audio_s, video_s, 1.0 / 25);
  EXPECT_GT(duration, 1.0);
  EXPECT_EQ(cues["metadata"]["timing"], "espeak-ng");
  // Contiguous cues from 0 to the end, values from the set.
  double t = 0;
  for (const auto& c : cues["mouthCues"]) {
    EXPECT_NEAR(c["start"].get<double>(), t, 1e-9);
    t = c["end"].get<double>();
    const std::string v = c["value"];
    EXPECT_NE(std::string("rest closed a i u e o").find(v), std::string::npos) << v;
  }
  EXPECT_NEAR(t, duration, 1e-9);
  EXPECT_GT(cues["phonemes"].size(), 20u);
  // The track: one row per frame.
  const auto track = landmarks::ReadTrackCsv(dir / "out.csv");
  EXPECT_EQ(static_cast<double>(track.frames.size()), std::round(duration * 25));
  EXPECT_GT(std::filesystem::file_size(dir / "sheet.png"), 10000u);

  // TSV and silent.
  const auto s = RunCommand(Q(ExpcapBinary()) + " -q speak " + Q(face) + " --text konnichiwa --no-audio -o " +
                            Q(dir / "silent.mp4") + " --cues " + Q(dir / "cues.tsv"));
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const auto silent = RunCommand("ffprobe -v error -show_streams -of json " + Q(dir / "silent.mp4"));
  EXPECT_EQ(nlohmann::json::parse(silent.out)["streams"].size(), 1u);
  const std::string tsv = Slurp(dir / "cues.tsv");
  EXPECT_EQ(tsv.rfind("0.0000\trest\n", 0), 0u) << tsv;
  EXPECT_NE(tsv.find("\tclosed\n"), std::string::npos);  // N closes the lips
}

// A generated person (not the mean face, which a caricature leaves nearly as it is).
std::filesystem::path WritePerson(const TempDir& dir) {
  const auto path = dir / "person.pts";
  landmarks::Shape face = samples::MakePerson(3, 7, 120.0).neutral_in_face;
  for (int k = 0; k < landmarks::kNumPoints; ++k) face[k] += Eigen::Vector2d(300, 260);
  landmarks::WritePts(face, path);
  return path;
}

double MaxDifference(const landmarks::Shape& a, const landmarks::Shape& b) {
  double d = 0;
  for (int k = 0; k < landmarks::kNumPoints; ++k) d = std::max(d, (a[k] - b[k]).norm());
  return d;
}

TEST(SpeakCli, SpeaksTheCaricatureTheCaricatureCommandDraws) {
  if (ExpcapBinary().empty()) GTEST_SKIP() << "expcap binary unknown";
  TempDir dir;
  const auto face_path = WritePerson(dir);
  const landmarks::Shape face = landmarks::ReadPts(face_path);
  const std::string bin = Q(ExpcapBinary()) + " -q ";
  // The rest frame (frame 0: lead-in) of each run is the face spoken.
  auto spoken = [&](const std::string& flags, const std::string& name) {
    const auto r = RunCommand(bin + "speak " + Q(face_path) + " --text あ --no-audio -o " + Q(dir / (name + ".mp4")) +
                              " --csv " + Q(dir / (name + ".csv")) + " " + flags);
    EXPECT_EQ(r.exit_code, 0) << flags << "\n" << r.err;
    const auto track = landmarks::ReadTrackCsv(dir / (name + ".csv"));
    EXPECT_FALSE(track.frames.empty());
    return track.frames.empty() ? landmarks::Shape() : track.frames.front().shape;
  };
  auto drawn = [&](const std::string& flags, const std::string& name) {
    const auto r = RunCommand(bin + "caricature " + Q(face_path) + " -o " + Q(dir / (name + ".svg")) + " --csv " +
                              Q(dir / (name + "_c.csv")) + " " + flags);
    EXPECT_EQ(r.exit_code, 0) << flags << "\n" << r.err;
    const auto rows = landmarks::ReadLandmarksCsv(dir / (name + "_c.csv"));
    EXPECT_EQ(rows.size(), 1u);
    return rows.empty() ? landmarks::Shape() : rows.front().shape;
  };
  // Intensity 1 for shapes and arrangement: the face as given (it meets the constraints).
  const landmarks::Shape as_given = spoken("--shape 1 --arrangement 1", "one");
  EXPECT_LT(MaxDifference(as_given, face), 1e-3);
  // The defaults and other flags: the caricature `expcap caricature` makes with the same flags.
  const landmarks::Shape by_default = spoken("", "default");
  EXPECT_GT(MaxDifference(by_default, face), 2.0);  // pixels, at an IOD of 120
  EXPECT_LT(MaxDifference(by_default, drawn("", "default")), 1e-3);
  // An eigenspace of 40 generated people, as `eigenspace build` would write it.
  std::vector<landmarks::Shape> people;
  for (int k = 10; k < 50; ++k) people.push_back(samples::MakePerson(k, 11, 100.0).neutral_in_face);
  caricature::SaveEigenspace(caricature::BuildEigenspace(people, {}, "40 generated people"), dir / "space.json");
  const std::string flags = "--shape 3 --arrangement 1.5 --part mouth=2 --space " + Q(dir / "space.json");
  const landmarks::Shape custom = spoken(flags, "custom");
  EXPECT_LT(MaxDifference(custom, drawn(flags, "custom")), 1e-3);
  EXPECT_GT(MaxDifference(custom, by_default), 1.0);
}

TEST(SpeakCli, BadInputIsOneLineErrorAndWritesNothing) {
  if (ExpcapBinary().empty()) GTEST_SKIP() << "expcap binary unknown";
  TempDir dir;
  const auto face = WriteFace(dir);
  const std::string bin = Q(ExpcapBinary()) + " -q speak ";
  const std::vector<std::string> bad = {
      bin + Q(face) + " -o " + Q(dir / "a.mp4"),                                       // no text
      bin + Q(face) + " --text 123 -o " + Q(dir / "a.mp4"),                            // nothing to say
      bin + Q(face) + " --text あ -o " + Q(dir / "a.mp4") + " --cues " + Q(dir / "c.txt"),  // format
      bin + Q(face) + " --text あ -o " + Q(dir / "a.mp4") + " --rate 0",               // rate
      bin + Q(dir / "missing.pts") + " --text あ -o " + Q(dir / "a.mp4"),              // no face
      bin + Q(face) + " --text あ -o " + Q(dir / "a.mp4") + " --csv " + Q(face),       // overwrite input
      bin + Q(face) + " --text あ -o " + Q(dir / "a.mp4") + " --width-weights 1,2",   // 2 weights
      bin + Q(face) + " --text-file " + Q(dir / "none.txt") + " -o " + Q(dir / "a.mp4"),
      bin + Q(face) + " --text あ -o " + Q(dir / "a.mp4") + " --space " + Q(dir / "bad_space.json"),
      bin + Q(face) + " --text あ -o " + Q(dir / "a.mp4") + " --space " + Q(dir / "no_space.json"),
      bin + Q(face) + " --text あ -o " + Q(dir / "a.mp4") + " --shape -1",
      bin + Q(face) + " --text あ -o " + Q(dir / "a.mp4") + " --part lips=2",
      bin + Q(face) + " --text あ -o " + Q(dir / "a.mp4") + " --rule median",
  };
  {
    std::ofstream(dir / "bad_space.json") << "{\"format\": \"expcap-eigenspace\", \"parts\": [1, 2";
  }
  for (const auto& cmd : bad) {
    const auto r = RunCommand(cmd);
    EXPECT_NE(r.exit_code, 0) << cmd;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << cmd << "\n" << r.err;
    EXPECT_EQ(r.err.rfind("expcap: error: ", 0), 0u) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "a.mp4")) << cmd;
  }
  EXPECT_TRUE(std::filesystem::exists(face));
}

}  // namespace
}  // namespace expcap::speech
