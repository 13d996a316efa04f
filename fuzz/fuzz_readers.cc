#include "fuzz_readers.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "expcap/averaging/expression.h"
#include "expcap/batch/manifest.h"
#include "expcap/capture/video_reader.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/landmarks/formats.h"
#include "expcap/landmarks/image_landmarks.h"
#include "expcap/landmarks/shape_model.h"
#include "expcap/library/exchange.h"
#include "expcap/normalize/motion.h"
#include "expcap/speech/population.h"
#include "expcap/tracking/shape_cascade.h"
#include "fuzz_input.h"

namespace expcap::fuzz {
namespace {

using landmarks::Shape;
using landmarks::ShapeSequence;

[[noreturn]] void Broken(const char* what) {
  std::fprintf(stderr, "accepted input breaks a reader's promise: %s\n", what);
  std::abort();
}

bool SameDouble(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

void CheckSameShape(const Shape& a, const Shape& b) {
  for (size_t p = 0; p < a.points.size(); ++p) {
    if (!SameDouble(a.points[p].x(), b.points[p].x()) ||
        !SameDouble(a.points[p].y(), b.points[p].y()))
      Broken("points changed by a write/read round trip");
  }
}

void CheckSameSequence(const ShapeSequence& a, const ShapeSequence& b) {
  if (a.frames.size() != b.frames.size()) Broken("frame count changed by a round trip");
  for (size_t i = 0; i < a.frames.size(); ++i) {
    const auto& fa = a.frames[i];
    const auto& fb = b.frames[i];
    if (fa.frame_index != fb.frame_index || fa.success != fb.success)
      Broken("frame index or success changed by a round trip");
    if (!SameDouble(fa.timestamp_s, fb.timestamp_s) || !SameDouble(fa.confidence, fb.confidence))
      Broken("timestamp or confidence changed by a round trip");
    CheckSameShape(fa.shape, fb.shape);
    if (fa.point_confidence.size() != fb.point_confidence.size())
      Broken("point confidence changed by a round trip");
    if (fa.stabilized_from_image.has_value() != fb.stabilized_from_image.has_value())
      Broken("stabilized_from_image changed by a round trip");
  }
}

std::string Text(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// Track CSV; the same reader sees the image landmarks CSV of `expcap landmarks` (it must refuse
// it: that format has its own reader, landmarks_csv below).
void TrackCsv(const uint8_t* data, size_t size) {
  const auto path = WriteInput(data, size, "input.csv");
  const ShapeSequence s = landmarks::ReadTrackCsv(path);
  const auto out = ScratchDir() / "written.csv";
  landmarks::WriteTrackCsv(s, out);
  CheckSameSequence(s, landmarks::ReadTrackCsv(out));
  ExpectResultOrError([&] { landmarks::ReadFirstShape(path); });
}

void ShapesJson(const uint8_t* data, size_t size) {
  const auto path = WriteInput(data, size, "input.json");
  const ShapeSequence s = landmarks::ReadSequenceJson(path);
  const auto out = ScratchDir() / "written.json";
  landmarks::WriteSequenceJson(s, out);
  CheckSameSequence(s, landmarks::ReadSequenceJson(out));
  ExpectResultOrError([&] { landmarks::ReadFirstShape(path); });
}

void Pts(const uint8_t* data, size_t size) {
  const auto path = WriteInput(data, size, "input.pts");
  ExpectResultOrError([&] { landmarks::ReadPtsRaw(path); });
  const Shape shape = landmarks::ReadPts(path);
  const auto out = ScratchDir() / "written.pts";
  landmarks::WritePts(shape, out);
  CheckSameShape(shape, landmarks::ReadPts(out));
}

void MotionJson(const uint8_t* data, size_t size) {
  const normalize::Motion m = normalize::MotionFromJsonText(Text(data, size), "input.json");
  const std::string again = normalize::MotionToJsonText(m);
  if (normalize::MotionToJsonText(normalize::MotionFromJsonText(again, "written.json")) != again)
    Broken("motion JSON text not stable under a round trip");
}

void ExpressionJson(const uint8_t* data, size_t size) {
  const averaging::Expression e = averaging::ExpressionFromJsonText(Text(data, size), "input.json");
  const std::string again = averaging::ExpressionToJsonText(e);
  if (averaging::ExpressionToJsonText(averaging::ExpressionFromJsonText(again, "written.json")) !=
      again)
    Broken("expression JSON text not stable under a round trip");
}

void LibraryJson(const uint8_t* data, size_t size) {
  const library::LibraryContent c = library::ContentFromJsonText(Text(data, size), "input.json");
  const std::string again = library::ContentToJsonText(c);
  if (library::ContentToJsonText(library::ContentFromJsonText(again, "written.json")) != again)
    Broken("library JSON text not stable under a round trip");
}

// The CSV folder: the input split at separator lines into the seven files, in this order;
// missing parts are missing files.
void LibraryCsv(const uint8_t* data, size_t size) {
  static const char* const kFiles[] = {"library.csv",      "people.csv",         "entries.csv",
                                       "entry_frames.csv", "averages.csv",       "average_frames.csv",
                                       "average_members.csv"};
  const auto dir = ScratchDir() / "library_csv";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::vector<std::string> parts = SplitFiles(data, size);
  for (size_t i = 0; i < parts.size() && i < std::size(kFiles); ++i) {
    std::ofstream(dir / kFiles[i], std::ios::binary) << parts[i];
  }
  library::ImportContent(dir);
}

// A container in memory (VideoReader::OpenBuffer): open, read every frame (at most 64, so that
// one input stays fast), seek back to the second frame's time and read once more.
void Video(const uint8_t* data, size_t size) {
  constexpr int kMaxFrames = 64;
  capture::VideoReaderOptions options;
  options.threads = 1;  // deterministic, and the fuzzer's process stays single-threaded
  auto reader = capture::VideoReader::OpenBuffer(Text(data, size), "input", options);
  capture::Frame frame;
  double second_s = -1;
  for (int i = 0; i < kMaxFrames && reader->Read(&frame); ++i) {
    if (frame.bgr.empty() || frame.bgr.type() != CV_8UC3) Broken("empty or non-BGR frame");
    if (i == 1) second_s = frame.timestamp_s;
  }
  if (second_s >= 0) {
    reader->SeekTo(second_s);
    reader->Read(&frame);
  }
}

// The batch manifest (batch/src/manifest.cc), and the --shard text of its first line.
void BatchManifest(const uint8_t* data, size_t size) {
  const auto path = WriteInput(data, size, "manifest.csv");
  const std::string text = Text(data, size);
  ExpectResultOrError([&] { batch::ParseShard(text.substr(0, text.find('\n'))); });
  batch::ReadManifest(path);
}

// The image landmarks CSV of `expcap landmarks` and `expcap caricature --csv`
// (landmarks/image_landmarks.h): accepted rows survive a write/read round trip bit for bit.
void LandmarksCsv(const uint8_t* data, size_t size) {
  const auto path = WriteInput(data, size, "input.csv");
  ExpectResultOrError([&] { landmarks::IsLandmarksCsv(path); });
  const std::vector<landmarks::ImageLandmarks> rows = landmarks::ReadLandmarksCsv(path);
  const auto out = ScratchDir() / "written.csv";
  landmarks::WriteLandmarksCsv(rows, out);
  const std::vector<landmarks::ImageLandmarks> again = landmarks::ReadLandmarksCsv(out);
  if (again.size() != rows.size()) Broken("row count changed by a round trip");
  for (size_t i = 0; i < rows.size(); ++i) {
    if (again[i].image != rows[i].image || again[i].success != rows[i].success)
      Broken("image name or success changed by a round trip");
    CheckSameShape(rows[i].shape, again[i].shape);
  }
}

// The point-distribution model file (`expcap shape-model build`, models/shape_model_59.json):
// an accepted model saves and loads to the same JSON text.
void ShapeModelJson(const uint8_t* data, size_t size) {
  const auto path = WriteInput(data, size, "model.json");
  const landmarks::PointDistributionModel m = landmarks::PointDistributionModel::Load(path);
  const std::string text = m.ToJson().dump();
  const auto out = ScratchDir() / "written.json";
  m.Save(out);
  if (landmarks::PointDistributionModel::Load(out).ToJson().dump() != text)
    Broken("shape model JSON not stable under a round trip");
}

// The caricature eigenspace file (caricature/src/eigenspace.cc, `--space`): an accepted file
// written exactly (0 digits) and read back must give the same text again.
void EigenspaceJson(const uint8_t* data, size_t size) {
  const auto path = WriteInput(data, size, "input.json");
  const caricature::Eigenspace space = caricature::LoadEigenspace(path);
  const std::string once = caricature::EigenspaceToJson(space).dump();
  const std::string twice = caricature::EigenspaceToJson(
      caricature::EigenspaceFromJson(nlohmann::json::parse(once), "written.json")).dump();
  if (once != twice) Broken("eigenspace JSON text not stable under a round trip");
}

// speech's mouth population table (speech/src/population_table.cc, models/mouth_population.json,
// `speak --mouth-population`): an accepted file written exactly and read back gives the same text,
// and interpolating it anywhere gives finite statistics with positive deviations.
void MouthPopulationJson(const uint8_t* data, size_t size) {
  const auto path = WriteInput(data, size, "input.json");
  const speech::MouthPopulationTable t = speech::LoadMouthPopulationTable(path);
  const std::string once = speech::MouthPopulationTableToJson(t).dump();
  const std::string twice =
      speech::MouthPopulationTableToJson(speech::MouthPopulationTableFromText(once, "written.json")).dump();
  if (once != twice) Broken("mouth population JSON text not stable under a round trip");
  for (double s : {0.0, t.shape.front(), 0.5 * (t.shape.front() + t.shape.back()), 11.0}) {
    const speech::MouthPopulation p = speech::PopulationAt(t, s, 0.5 * (t.arrangement.front() + t.arrangement.back()));
    if (!(std::isfinite(p.width_mean) && p.width_std > 0 && p.thickness_std > 0)) {
      Broken("mouth population interpolated to a non-finite or non-positive statistic");
    }
  }
}

// The compiled shape predictor (tracking/shape_cascade.h, written by the build): an accepted file
// is written back to the same bytes, and a fit with it on a small image stays inside the arrays.
void ShapeCascade(const uint8_t* data, size_t size) {
  const std::string bytes = Text(data, size);
  tracking::ShapeCascade::SourceStamp stamp;
  const tracking::ShapeCascade c = tracking::ShapeCascade::ParseCompiled(bytes, "input.cascade", &stamp);
  if (c.Compiled(stamp) != bytes) Broken("compiled cascade not the same bytes after a round trip");
  const cv::Mat image(48, 48, CV_8UC1, cv::Scalar::all(100));
  if (c.Fit(image, cv::Rect(4, 4, 40, 40)).size() != static_cast<size_t>(c.num_parts())) {
    Broken("compiled cascade fit the wrong number of points");
  }
}

}  // namespace

const std::vector<ReaderTarget>& ReaderTargets() {
  static const std::vector<ReaderTarget> targets = {
      {"track_csv", &TrackCsv},        {"shapes_json", &ShapesJson},
      {"pts", &Pts},                   {"motion_json", &MotionJson},
      {"expression_json", &ExpressionJson}, {"library_json", &LibraryJson},
      {"library_csv", &LibraryCsv},    {"video", &Video},
      {"batch_manifest", &BatchManifest}, {"landmarks_csv", &LandmarksCsv},
      {"shape_model_json", &ShapeModelJson}, {"eigenspace_json", &EigenspaceJson},
      {"mouth_population_json", &MouthPopulationJson}, {"shape_cascade", &ShapeCascade},
  };
  return targets;
}

const ReaderTarget& FindReaderTarget(std::string_view name) {
  for (const auto& t : ReaderTargets()) {
    if (t.name == name) return t;
  }
  std::fprintf(stderr, "no fuzz target '%.*s'\n", static_cast<int>(name.size()), name.data());
  std::abort();
}

}  // namespace expcap::fuzz
