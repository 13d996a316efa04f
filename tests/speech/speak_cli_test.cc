// `expcap speak` end to end: a generated face says a sentence; the MP4 has an AAC stream as long as
// the video (within a frame), the cues are contiguous and match the track, and bad input gives a
// one-line error and writes nothing.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "expcap/capture/image_io.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/landmarks/formats.h"
#include "expcap/landmarks/image_landmarks.h"
#include "expcap/samples/synthetic.h"
#include "expcap/speech/mouth.h"
#include "expcap/speech/population.h"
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

// The generated face as 68 iBUG points (inner lips on the seam), the lower lip lowered by `gap`
// times the lips' thickness: with the inner lips `speak` can tell an open mouth.
std::filesystem::path WriteIbug68(const TempDir& dir, const std::string& name, double gap) {
  landmarks::Shape face = samples::MeanNeutralShape() * 120.0;
  for (int k = 0; k < landmarks::kNumPoints; ++k) face[k] += Eigen::Vector2d(300, 260);
  std::vector<Eigen::Vector2d> p(68);
  for (int i = 0; i < 28; ++i) p[static_cast<size_t>(i)] = face[i];
  p[28] = 0.5 * (face[27] + face[28]);
  for (int i = 29; i < 60; ++i) p[static_cast<size_t>(i)] = face[i - 1];
  p[60] = p[48];
  p[64] = p[54];
  for (auto [up, low, in_up, in_low] : {std::array{50, 58, 61, 67}, std::array{51, 57, 62, 66}, std::array{52, 56, 63, 65}}) {
    const Eigen::Vector2d seam = 0.5 * (p[static_cast<size_t>(up)] + p[static_cast<size_t>(low)]);
    p[static_cast<size_t>(in_up)] = p[static_cast<size_t>(in_low)] = seam;
  }
  const double lips = p[57].y() - p[51].y();
  for (int i : {55, 56, 57, 58, 59, 65, 66, 67}) p[static_cast<size_t>(i)].y() += gap * lips;
  const auto path = dir / name;
  landmarks::WritePtsRaw(p, path);
  return path;
}

// --hair: the hair of the photograph the points are on, drawn under the lines of every frame and
// of the sheet (as `expcap caricature --hair`). A generated portrait with dark hair: the sheet
// with it has the hair's dark mass above each face, the one without has only lines; a photograph
// that cannot be read is a one-line error before anything is written.
TEST(SpeakCli, TheHairOfThePhotographIsDrawn) {
  if (ExpcapBinary().empty()) GTEST_SKIP() << "expcap binary unknown";
  TempDir dir;
  samples::Person person = samples::MakePerson(3, 303);
  person.look.hair = {25, 25, 30};
  samples::ClipOptions co;
  co.expression = samples::Expression::kNeutral;
  co.frames = 1;
  co.width = co.height = 512;
  co.iod_px = 110;
  const samples::ClipGenerator clip(person, co);
  landmarks::Shape truth;
  const cv::Mat frame = clip.RenderFrame(0, &truth);
  std::vector<uint8_t> png;
  ASSERT_TRUE(capture::EncodeImage(".png", frame, png));
  std::ofstream(dir / "photo.png", std::ios::binary).write(reinterpret_cast<const char*>(png.data()),
                                                            static_cast<std::streamsize>(png.size()));
  landmarks::WritePts(truth, dir / "photo.pts");
  const std::string bin = Q(ExpcapBinary()) + " -q speak " + Q(dir / "photo.pts") + " --text あ --no-audio ";
  ASSERT_EQ(RunCommand(bin + "-o " + Q(dir / "plain.mp4") + " --sheet " + Q(dir / "plain.png")).exit_code, 0);
  const auto r = RunCommand(bin + "--hair " + Q(dir / "photo.png") + " -o " + Q(dir / "hair.mp4") + " --sheet " +
                            Q(dir / "hair.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto dark = [](const std::filesystem::path& p) {
    const cv::Mat grey = capture::ReadImage(p, cv::IMREAD_GRAYSCALE);
    return grey.empty() ? -1 : cv::countNonZero(grey < 60);
  };
  const int plain = dark(dir / "plain.png"), hair = dark(dir / "hair.png");
  std::printf("dark pixels of the sheet: %d without --hair, %d with\n", plain, hair);
  ASSERT_GT(plain, 0);
  EXPECT_GT(hair - plain, plain);  // the hair adds more dark than all the lines, mouths and labels
  EXPECT_TRUE(std::filesystem::exists(dir / "hair.mp4"));

  const auto bad = RunCommand(bin + "--hair " + Q(dir / "missing.png") + " -o " + Q(dir / "bad.mp4"));
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--hair"), std::string::npos) << bad.err;
  EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.mp4"));
}

TEST(SpeakCli, AnOpenMouthIsSaidInOneLine) {
  if (ExpcapBinary().empty()) GTEST_SKIP() << "expcap binary unknown";
  TempDir dir;
  const std::string bin = Q(ExpcapBinary()) + " speak ";
  auto warnings = [&](const std::filesystem::path& face) {
    const auto r = RunCommand(bin + Q(face) + " --text あ --no-audio -o " + Q(dir / "o.mp4"));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    std::vector<std::string> lines;
    std::istringstream in(r.err);
    for (std::string line; std::getline(in, line);) {
      if (line.find("warning") != std::string::npos) lines.push_back(line);
    }
    return lines;
  };
  EXPECT_TRUE(warnings(WriteIbug68(dir, "closed.pts", 0.0)).empty());
  EXPECT_TRUE(warnings(WriteIbug68(dir, "ajar.pts", 0.3)).empty());  // parted by 0.3 of the lips
  const auto open = warnings(WriteIbug68(dir, "open.pts", 0.9));
  ASSERT_EQ(open.size(), 1u);
  EXPECT_NE(open[0].find("open.pts: the mouth is open (inner-lip gap over lip thickness 0.90 > 0.50)"),
            std::string::npos) << open[0];
  // A 59-point face: the outer contour's height over width (0.9 / (1 + 0.9) of a thick mouth).
  const landmarks::Shape tall = landmarks::ReadPts(WriteIbug68(dir, "tall68.pts", 3.0));
  landmarks::WritePts(tall, dir / "tall59.pts");
  const auto outer = warnings(dir / "tall59.pts");
  ASSERT_EQ(outer.size(), CheckOpenMouthOuter(tall).open ? 1u : 0u);
  ASSERT_TRUE(CheckOpenMouthOuter(tall).open) << CheckOpenMouthOuter(tall).value;
  EXPECT_NE(outer[0].find("outer lip height over width"), std::string::npos) << outer[0];
}

// The population speak classifies against is the shipped table at the caricature's intensities
// (the mouth's shape intensity and the arrangement's), printed on the summary; a --space of the
// user's falls back to the faces at intensity 1 (one warning line) unless a table is given.
TEST(SpeakCli, ThePopulationIsThatOfTheCaricaturesIntensity) {
  if (ExpcapBinary().empty()) GTEST_SKIP() << "expcap binary unknown";
  TempDir dir;
  const auto face = WritePerson(dir);
  const std::string bin = Q(ExpcapBinary()) + " speak " + Q(face) + " --text あ --no-audio -o " + Q(dir / "p.mp4") + " ";
  auto line = [](const std::string& out) {
    const size_t at = out.find("mouths classified against ");
    return at == std::string::npos ? std::string() : out.substr(at, out.find('\n', at) - at);
  };
  auto expected = [](const MouthPopulation& p) {
    char buf[160];
    std::snprintf(buf, sizeof buf, ": width/IOD %.3f +- %.3f, thickness/IOD %.3f +- %.3f", p.width_mean, p.width_std,
                  p.thickness_mean, p.thickness_std);
    return std::string(buf);
  };
  const MouthPopulationTable& table = DefaultMouthPopulationTable();
  for (const auto& [flags, shape, arrangement] :
       {std::tuple{std::string(""), 2.5, 2.0}, std::tuple{std::string("--shape 1 --arrangement 1"), 1.0, 1.0},
        std::tuple{std::string("--shape 2 --arrangement 3 --part mouth=1.25"), 1.25, 3.0}}) {
    const auto r = RunCommand(bin + flags);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string got = line(r.out);
    const MouthPopulation want = PopulationAt(table, shape, arrangement);
    EXPECT_NE(got.find(expected(want)), std::string::npos) << flags << ": " << got << " vs " << expected(want);
    EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  }
  // A user's eigenspace: the fallback, said once; with a table of its own, that table.
  std::vector<landmarks::Shape> people;
  for (int k = 10; k < 40; ++k) people.push_back(samples::MakePerson(k, 11, 100.0).neutral_in_face);
  caricature::SaveEigenspace(caricature::BuildEigenspace(people, {}, "30 generated people"), dir / "space.json");
  const auto fallback = RunCommand(bin + "--space " + Q(dir / "space.json"));
  ASSERT_EQ(fallback.exit_code, 0) << fallback.err;
  EXPECT_NE(line(fallback.out).find(expected(DefaultMouthPopulation())), std::string::npos) << fallback.out;
  const size_t first = fallback.err.find("warning");
  EXPECT_NE(first, std::string::npos) << fallback.err;
  EXPECT_EQ(fallback.err.find("warning", first + 1), std::string::npos) << fallback.err;
  EXPECT_NE(fallback.err.find("--space without --mouth-population"), std::string::npos) << fallback.err;
  std::filesystem::create_directories(dir / "people");
  for (size_t k = 0; k < people.size(); ++k) {
    landmarks::WritePts(people[k], dir / "people" / ("person" + std::to_string(k) + ".pts"));
  }
  const auto built = RunCommand(Q(ExpcapBinary()) + " -q eigenspace mouth-population " + Q(dir / "people") + " --space " +
                                Q(dir / "space.json") + " --shape-grid 1,3 --arrangement-grid 1,2 -o " +
                                Q(dir / "pop.json") + " --provenance 'thirty people'");
  ASSERT_EQ(built.exit_code, 0) << built.err;
  const MouthPopulationTable own = LoadMouthPopulationTable(dir / "pop.json");
  EXPECT_EQ(own.training_size, 30);
  EXPECT_EQ(own.space, "30 generated people");
  const auto with_table = RunCommand(bin + "--space " + Q(dir / "space.json") + " --mouth-population " +
                                     Q(dir / "pop.json") + " --shape 2 --arrangement 1.5");
  ASSERT_EQ(with_table.exit_code, 0) << with_table.err;
  EXPECT_NE(line(with_table.out).find("thirty people, as caricatures at shape 2, arrangement 1.5 (interpolated)"),
            std::string::npos) << with_table.out;
  EXPECT_NE(line(with_table.out).find(expected(PopulationAt(own, 2, 1.5))), std::string::npos) << with_table.out;
  EXPECT_EQ(with_table.err.find("warning"), std::string::npos) << with_table.err;
}

TEST(SpeakCli, MouthPopulationCommandRefusesBadInputInOneLine) {
  if (ExpcapBinary().empty()) GTEST_SKIP() << "expcap binary unknown";
  TempDir dir;
  const auto face = WriteFace(dir);
  const auto other = WritePerson(dir);
  const std::string bin = Q(ExpcapBinary()) + " -q eigenspace mouth-population ";
  const std::string faces = Q(face) + " " + Q(other);
  const auto out = dir / "pop.json";
  const std::vector<std::string> bad = {
      bin + faces + " -o " + Q(out) + " --shape-grid 2,1",         // not ascending
      bin + faces + " -o " + Q(out) + " --arrangement-grid 1,11",  // beyond 10
      bin + faces + " -o " + Q(out) + " --digits 2",
      bin + Q(face) + " -o " + Q(out),                             // one face
      bin + faces + " -o " + Q(dir / "pop.txt"),                   // not .json
      bin + faces + " -o " + Q(face),                              // overwrite an input
      bin + faces + " -o " + Q(out) + " --space " + Q(dir / "none.json"),
  };
  for (const auto& cmd : bad) {
    const auto r = RunCommand(cmd);
    EXPECT_NE(r.exit_code, 0) << cmd;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << cmd << "\n" << r.err;
    EXPECT_EQ(r.err.rfind("expcap: error: ", 0), 0u) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << cmd;
  }
  EXPECT_NO_THROW(landmarks::ReadPts(face));  // not overwritten: still a points file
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
      bin + Q(face) + " --text あ -o " + Q(dir / "a.mp4") + " --mouth-population " + Q(dir / "bad_space.json"),
      bin + Q(face) + " --text あ -o " + Q(dir / "a.mp4") + " --mouth-population " + Q(dir / "none.json"),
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
