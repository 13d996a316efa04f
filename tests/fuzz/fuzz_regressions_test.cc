// Every input a fuzz target found a defect with is kept in fuzz/regressions/<target>/ and must now
// be refused by that target's reader with a one-line expcap::Error (the fixed behaviour), under
// whatever configuration the tests are built in (the sanitizer stage included). The harness itself
// is checked too: well-formed files the writers made are accepted, an empty input is refused.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "expcap/capture/video_writer.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/landmarks/formats.h"
#include "expcap/landmarks/image_landmarks.h"
#include "expcap/landmarks/shape_model.h"
#include "expcap/samples/synthetic.h"
#include "expcap/speech/population.h"
#include "fuzz_readers.h"
#include "test_support.h"

namespace expcap::fuzz {
namespace {

std::string ReadBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void Read(std::string_view target, const std::string& bytes) {
  FindReaderTarget(target).read(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
}

// The message of the expcap::Error `target` throws for `bytes`, or a description of what it did
// instead.
std::string ErrorOf(std::string_view target, const std::string& bytes) {
  try {
    Read(target, bytes);
  } catch (const Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("<not an expcap::Error: ") + e.what() + ">";
  }
  return "<accepted>";
}

TEST(FuzzRegressions, EveryKeptFindingIsRefusedWithOneLine) {
  const std::filesystem::path root = EXPCAP_FUZZ_REGRESSIONS;
  int checked = 0;
  for (const auto& target : ReaderTargets()) {
    const auto dir = root / std::string(target.name);
    if (!std::filesystem::is_directory(dir)) continue;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      if (entry.path().filename() == "README.md") continue;
      const std::string message = ErrorOf(target.name, ReadBytes(entry.path()));
      SCOPED_TRACE(std::string(target.name) + "/" + entry.path().filename().string());
      EXPECT_FALSE(message.empty());
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
      EXPECT_NE(message.front(), '<') << message;
      ++checked;
    }
  }
  std::printf("%d kept findings refused\n", checked);
}

TEST(FuzzRegressions, EmptyInputIsRefusedByEveryReader) {
  for (const auto& target : ReaderTargets()) {
    const std::string message = ErrorOf(target.name, "");
    EXPECT_NE(message.front(), '<') << target.name << ": " << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << target.name << ": " << message;
  }
}

landmarks::ShapeSequence SomeSequence() {
  landmarks::ShapeSequence s;
  for (int k = 0; k < 3; ++k) {
    landmarks::FrameRecord f;
    f.frame_index = k;
    f.timestamp_s = k / 25.0;
    f.success = k != 1;
    f.confidence = f.success ? 0.75 : 0.0;
    if (f.success) {
      for (int p = 0; p < landmarks::kNumPoints; ++p)
        f.shape[p] = Eigen::Vector2d(100 + 3.25 * p + k, 80 + 1.5 * p - 0.1 * k);
    }
    s.frames.push_back(f);
  }
  return s;
}

TEST(FuzzRegressions, WellFormedFilesAreAccepted) {
  testing::TempDir dir;
  const auto seq = SomeSequence();
  landmarks::WriteTrackCsv(seq, dir / "t.csv");
  EXPECT_NO_THROW(Read("track_csv", ReadBytes(dir / "t.csv")));
  landmarks::WriteSequenceJson(seq, dir / "t.json");
  EXPECT_NO_THROW(Read("shapes_json", ReadBytes(dir / "t.json")));
  landmarks::WritePts(seq.frames[0].shape, dir / "t.pts");
  EXPECT_NO_THROW(Read("pts", ReadBytes(dir / "t.pts")));

  std::vector<landmarks::ImageLandmarks> rows(2);
  rows[0] = {"a, b.png", true, seq.frames[0].shape};
  rows[1].image = "blank.png";
  landmarks::WriteLandmarksCsv(rows, dir / "l.csv");
  EXPECT_NO_THROW(Read("landmarks_csv", ReadBytes(dir / "l.csv")));

  std::vector<landmarks::Shape> people;  // five generated people's neutral faces
  for (int j = 1; j <= 5; ++j) people.push_back(samples::MakePerson(j, 40 + j).neutral_in_face);
  landmarks::PointDistributionModel::Build(people).Save(dir / "m.json");
  EXPECT_NO_THROW(Read("shape_model_json", ReadBytes(dir / "m.json")));

  auto writer = capture::VideoWriter::Open(dir / "v.mp4", 64, 48);
  for (int k = 0; k < 5; ++k) writer->Write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(40 * k, 90, 200)));
  writer->Close();
  EXPECT_NO_THROW(Read("video", ReadBytes(dir / "v.mp4")));

  // A caricature eigenspace as `expcap eigenspace build --digits 6` writes it (rounded: the reader
  // re-orthonormalises, and the exact text of that must then be stable).
  std::vector<landmarks::Shape> faces;
  for (int i = 0; i < 6; ++i) faces.push_back(samples::MakePerson(i, 10 + static_cast<uint64_t>(i)).neutral_in_face);
  caricature::SaveEigenspace(caricature::BuildEigenspace(faces), dir / "space.json", 6);
  EXPECT_NO_THROW(Read("eigenspace_json", ReadBytes(dir / "space.json")));

  // A mouth population table as `expcap eigenspace mouth-population --digits 6` writes it.
  speech::SaveMouthPopulationTable(
      speech::BuildMouthPopulationTable(faces, caricature::BuildEigenspace(faces), {1, 2}, {1, 3}), dir / "pop.json", 6);
  EXPECT_NO_THROW(Read("mouth_population_json", ReadBytes(dir / "pop.json")));
  EXPECT_NE(ErrorOf("mouth_population_json", "{\"format\": \"expcap-mouth-population\"}").find("format_version"),
            std::string::npos);
}

}  // namespace
}  // namespace expcap::fuzz
