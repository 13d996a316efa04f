// Readers and writers of JSON, track CSV and .pts: exact round trips, strict refusal of malformed
// files (asserting on the message, which must name file, line/frame and field), and real iBUG
// annotations from shared/data.
#include "expcap/landmarks/formats.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "expcap/base/error.h"
#include "test_support.h"

namespace expcap::landmarks {
namespace {

using ::testing::HasSubstr;
using expcap::testing::SharedDataDir;
using expcap::testing::TempDir;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void WriteText(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

std::string ReadText(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream ss(text);
  std::string line;
  while (std::getline(ss, line)) lines.push_back(line);
  return lines;
}

std::string JoinLines(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

// Message of the expcap::Error thrown by fn, or "" (and a test failure) if none was thrown.
template <typename Fn>
std::string ErrorOf(Fn&& fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw a non-expcap exception: " << e.what();
    return "";
  }
  ADD_FAILURE() << "no expcap::Error thrown";
  return "";
}

// Doubles across many magnitudes, so that a writer with too few digits would lose bits.
double RandomDouble(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> mant(-1.0, 1.0);
  std::uniform_int_distribution<int> exp(-30, 30), kind(0, 3);
  switch (kind(rng)) {
    case 0: return mant(rng) * 2000.0;
    case 1: return mant(rng) * std::pow(10.0, exp(rng));
    case 2: return std::round(mant(rng) * 1000.0);  // integral values
    default: return std::nextafter(mant(rng) * 640.0, 1e9);
  }
}

ShapeSequence RandomSequence(std::mt19937_64& rng, bool with_json_extras) {
  std::uniform_int_distribution<int> n_frames(1, 12), coin(0, 3);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  ShapeSequence seq;
  seq.meta.source = "clip \"ä\".mp4";
  seq.meta.source_sha256 = "ab12";
  seq.meta.fps = 29.97;
  seq.meta.width = 640;
  seq.meta.height = 480;
  seq.meta.generator = "expcap test";
  seq.meta.settings_json = R"({"block":15,"search":[4,5.5]})";
  const int n = n_frames(rng);
  int64_t index = 0;
  for (int k = 0; k < n; ++k) {
    FrameRecord f;
    index += 1 + coin(rng);
    f.frame_index = index;
    f.timestamp_s = static_cast<double>(index) / 29.97 + RandomDouble(rng) * 1e-9;
    f.success = coin(rng) != 0;
    f.confidence = unit(rng);
    for (int i = 0; i < kNumPoints; ++i) f.shape[i] = {RandomDouble(rng), RandomDouble(rng)};
    if (!f.success) {
      // An unsuccessful frame carries no points, some, or all of them.
      const int mode = coin(rng);
      for (int i = 0; i < kNumPoints; ++i) {
        if (mode == 0 || (mode == 1 && i % 3 == 0)) f.shape[i] = {kNaN, kNaN};
        if (mode == 2 && i % 5 == 0) f.shape[i].y() = kNaN;
      }
    }
    if (with_json_extras && coin(rng) != 0) {
      for (int i = 0; i < kNumPoints; ++i) f.point_confidence.push_back(unit(rng));
    }
    if (with_json_extras && coin(rng) != 0) {
      Affine2d a;
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < 3; ++c) a(r, c) = RandomDouble(rng);
      f.stabilized_from_image = a;
    }
    seq.frames.push_back(std::move(f));
  }
  return seq;
}

// Bit-exact equality, NaN equal to NaN.
bool SameDouble(double a, double b) {
  if (std::isnan(a) && std::isnan(b)) return true;
  return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b);
}

void ExpectSameFrames(const ShapeSequence& a, const ShapeSequence& b) {
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (size_t k = 0; k < a.frames.size(); ++k) {
    const FrameRecord& fa = a.frames[k];
    const FrameRecord& fb = b.frames[k];
    EXPECT_EQ(fa.frame_index, fb.frame_index);
    EXPECT_TRUE(SameDouble(fa.timestamp_s, fb.timestamp_s)) << fa.timestamp_s << " " << fb.timestamp_s;
    EXPECT_EQ(fa.success, fb.success);
    EXPECT_TRUE(SameDouble(fa.confidence, fb.confidence));
    for (int i = 0; i < kNumPoints; ++i) {
      for (int c = 0; c < 2; ++c) {
        ASSERT_TRUE(SameDouble(fa.shape[i][c], fb.shape[i][c]))
            << "frame " << k << " point " << i << " coord " << c << ": " << fa.shape[i][c]
            << " vs " << fb.shape[i][c];
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Round trips

TEST(FormatsRoundTrip, JsonPreservesEveryValueBitExactly) {
  TempDir dir;
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 40; ++trial) {
    const ShapeSequence seq = RandomSequence(rng, true);
    const auto path = dir / "seq.json";
    WriteSequenceJson(seq, path);
    const ShapeSequence back = ReadSequenceJson(path);
    ExpectSameFrames(seq, back);
    for (size_t k = 0; k < seq.frames.size(); ++k) {
      const auto& fa = seq.frames[k];
      const auto& fb = back.frames[k];
      ASSERT_EQ(fa.point_confidence.size(), fb.point_confidence.size());
      for (size_t i = 0; i < fa.point_confidence.size(); ++i) {
        EXPECT_TRUE(SameDouble(fa.point_confidence[i], fb.point_confidence[i]));
      }
      ASSERT_EQ(fa.stabilized_from_image.has_value(), fb.stabilized_from_image.has_value());
      if (fa.stabilized_from_image) {
        for (int r = 0; r < 2; ++r)
          for (int c = 0; c < 3; ++c)
            EXPECT_TRUE(SameDouble((*fa.stabilized_from_image)(r, c), (*fb.stabilized_from_image)(r, c)));
      }
    }
    EXPECT_EQ(back.meta.source, seq.meta.source);
    EXPECT_EQ(back.meta.source_sha256, seq.meta.source_sha256);
    EXPECT_TRUE(SameDouble(back.meta.fps, seq.meta.fps));
    EXPECT_EQ(back.meta.width, 640);
    EXPECT_EQ(back.meta.height, 480);
    EXPECT_EQ(back.meta.scheme, "expcap59");
    EXPECT_EQ(back.meta.coordinate_frame, "image");
    EXPECT_EQ(back.meta.generator, seq.meta.generator);
    EXPECT_EQ(nlohmann::json::parse(back.meta.settings_json),
              nlohmann::json::parse(seq.meta.settings_json));
  }
}

TEST(FormatsRoundTrip, JsonIsSelfDescribing) {
  TempDir dir;
  std::mt19937_64 rng(12);
  ShapeSequence seq = RandomSequence(rng, false);
  seq.meta.coordinate_frame = "canonical";
  WriteSequenceJson(seq, dir / "s.json");
  const auto doc = nlohmann::json::parse(ReadText(dir / "s.json"));
  EXPECT_EQ(doc["format"], "expcap-shapes");
  EXPECT_EQ(doc["version"], kJsonFormatVersion);
  EXPECT_EQ(doc["scheme"], "expcap59");
  EXPECT_EQ(doc["metadata"]["coordinate_frame"], "canonical");
  EXPECT_EQ(doc["frames"].size(), seq.frames.size());
  EXPECT_EQ(ReadSequenceJson(dir / "s.json").meta.coordinate_frame, "canonical");
}

TEST(FormatsRoundTrip, CsvPreservesEveryValueBitExactly) {
  TempDir dir;
  std::mt19937_64 rng(21);
  for (int trial = 0; trial < 40; ++trial) {
    const ShapeSequence seq = RandomSequence(rng, false);
    const auto path = dir / "track.csv";
    WriteTrackCsv(seq, path);
    ExpectSameFrames(seq, ReadTrackCsv(path));
    // And by extension.
    WriteAnyPoints(seq, dir / "any.CSV");
    ExpectSameFrames(seq, ReadAnyPoints(dir / "any.CSV"));
  }
}

TEST(FormatsRoundTrip, CsvHeaderIsTheDocumentedOne) {
  TempDir dir;
  ShapeSequence seq;
  WriteTrackCsv(seq, dir / "t.csv");
  const auto lines = SplitLines(ReadText(dir / "t.csv"));
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_THAT(lines[0], ::testing::StartsWith("frame,timestamp,confidence,success,x_0,x_1,"));
  EXPECT_THAT(lines[0], HasSubstr(",x_58,y_0,"));
  EXPECT_THAT(lines[0], ::testing::EndsWith(",y_58"));
  EXPECT_TRUE(ReadTrackCsv(dir / "t.csv").frames.empty());
}

TEST(FormatsRoundTrip, Pts59And68PreserveEveryValueBitExactly) {
  TempDir dir;
  std::mt19937_64 rng(31);
  for (int trial = 0; trial < 40; ++trial) {
    Shape s;
    for (int i = 0; i < kNumPoints; ++i) s[i] = {RandomDouble(rng), RandomDouble(rng)};
    WritePts(s, dir / "s.pts");
    const Shape back = ReadPts(dir / "s.pts");
    for (int i = 0; i < kNumPoints; ++i) {
      ASSERT_TRUE(SameDouble(back[i].x(), s[i].x()) && SameDouble(back[i].y(), s[i].y())) << i;
    }
    std::vector<Eigen::Vector2d> raw68(kNumIbugPoints);
    for (auto& p : raw68) p = {RandomDouble(rng), RandomDouble(rng)};
    WritePtsRaw(raw68, dir / "r.pts");
    const auto raw_back = ReadPtsRaw(dir / "r.pts");
    ASSERT_EQ(raw_back.size(), raw68.size());
    for (size_t i = 0; i < raw68.size(); ++i) {
      ASSERT_TRUE(SameDouble(raw_back[i].x(), raw68[i].x()) &&
                  SameDouble(raw_back[i].y(), raw68[i].y()));
    }
    // 68 points map to 59 by the scheme.
    const Shape mapped = ReadPts(dir / "r.pts");
    for (int i = 0; i < kNumPoints; ++i) {
      EXPECT_EQ(mapped[i], raw68[static_cast<size_t>(ToIbug68(i))]);
    }
  }
}

TEST(FormatsRoundTrip, ShapeFromIbug68DropsPoint28AndInnerLips) {
  std::vector<Eigen::Vector2d> ibug(kNumIbugPoints);
  for (int k = 0; k < kNumIbugPoints; ++k) ibug[static_cast<size_t>(k)] = {k, 100 + k};
  const Shape s = ShapeFromIbug68(ibug);
  for (int i = 0; i < kNumPoints; ++i) {
    const int expected = i < 28 ? i : i + 1;
    EXPECT_EQ(s[i].x(), expected) << i;
  }
  EXPECT_THAT(ErrorOf([&] { ShapeFromIbug68(std::vector<Eigen::Vector2d>(59)); }),
              HasSubstr("expected 68"));
}

TEST(FormatsRoundTrip, PtsBecomesOneSuccessfulFrameAndFirstShapeIsFound) {
  TempDir dir;
  Shape s = Shape::Zero();
  for (int i = 0; i < kNumPoints; ++i) s[i] = {i, 2 * i};
  WritePts(s, dir / "a.pts");
  const ShapeSequence seq = ReadAnyPoints(dir / "a.pts");
  ASSERT_EQ(seq.frames.size(), 1u);
  EXPECT_TRUE(seq.frames[0].success);
  EXPECT_EQ(seq.frames[0].frame_index, 0);
  EXPECT_EQ(seq.frames[0].shape[58], s[58]);

  ShapeSequence track;
  FrameRecord lost;
  lost.frame_index = 0;
  track.frames.push_back(lost);
  FrameRecord ok;
  ok.frame_index = 1;
  ok.success = true;
  ok.shape = s * 3.0;
  track.frames.push_back(ok);
  WriteAnyPoints(track, dir / "t.json");
  EXPECT_EQ(ReadFirstShape(dir / "t.json")[10], s[10] * 3.0);
  track.frames.pop_back();
  WriteAnyPoints(track, dir / "lost.csv");
  EXPECT_THAT(ErrorOf([&] { ReadFirstShape(dir / "lost.csv"); }), HasSubstr("no successful frame"));
}

// ---------------------------------------------------------------------------------------------
// Malformed CSV

class MalformedCsv : public ::testing::Test {
 protected:
  void SetUp() override {
    ShapeSequence seq;
    for (int k = 0; k < 3; ++k) {
      FrameRecord f;
      f.frame_index = k;
      f.timestamp_s = k * 0.04;
      f.success = true;
      f.confidence = 0.9;
      f.shape = Shape::Zero();
      for (int i = 0; i < kNumPoints; ++i) f.shape[i] = {100 + i, 200 + k};
      seq.frames.push_back(f);
    }
    WriteTrackCsv(seq, path_);
    lines_ = SplitLines(ReadText(path_));
    ASSERT_EQ(lines_.size(), 4u);
  }
  // Replaces column `col` (0-based) of line `line` (0-based) and returns the reader's error.
  std::string WithField(size_t line, size_t col, const std::string& value) {
    auto lines = lines_;
    std::vector<std::string> fields;
    std::stringstream ss(lines[line]);
    std::string f;
    while (std::getline(ss, f, ',')) fields.push_back(f);
    if (lines[line].back() == ',') fields.push_back("");
    fields.at(col) = value;
    std::string joined;
    for (size_t c = 0; c < fields.size(); ++c) joined += (c ? "," : "") + fields[c];
    lines[line] = joined;
    WriteText(path_, JoinLines(lines));
    return ErrorOf([&] { ReadTrackCsv(path_); });
  }
  std::string WithText(const std::string& text) {
    WriteText(path_, text);
    return ErrorOf([&] { ReadTrackCsv(path_); });
  }
  TempDir dir_;
  std::filesystem::path path_ = dir_ / "track.csv";
  std::vector<std::string> lines_;
};

TEST_F(MalformedCsv, NonNumericFieldNamesFileLineAndField) {
  // Column 4 + 7 = x_7, on file line 3 (the second data row).
  const std::string msg = WithField(2, 4 + 7, "abc");
  EXPECT_THAT(msg, HasSubstr(path_.string() + ":3:"));
  EXPECT_THAT(msg, HasSubstr("field x_7"));
  EXPECT_THAT(msg, HasSubstr("not a number 'abc'"));
}

TEST_F(MalformedCsv, NaNOrInfInSuccessfulRowIsRefused) {
  EXPECT_THAT(WithField(1, 4 + kNumPoints + 3, "nan"), HasSubstr("track.csv:2: field y_3: not finite"));
  EXPECT_THAT(WithField(3, 4, "inf"), HasSubstr("track.csv:4: field x_0: not finite"));
  EXPECT_THAT(WithField(1, 4 + 12, ""), HasSubstr("track.csv:2: field x_12: empty"));
}

TEST_F(MalformedCsv, UnsuccessfulRowMayCarryEmptyOrNaNPoints) {
  auto lines = lines_;
  std::string row = "5,0.2,0,0";
  for (int i = 0; i < 2 * kNumPoints; ++i) row += i % 2 ? ",nan" : ",";
  lines.push_back(row);
  WriteText(path_, JoinLines(lines));
  const ShapeSequence seq = ReadTrackCsv(path_);
  ASSERT_EQ(seq.frames.size(), 4u);
  EXPECT_FALSE(seq.frames[3].success);
  EXPECT_TRUE(std::isnan(seq.frames[3].shape[0].x()));
  EXPECT_TRUE(std::isnan(seq.frames[3].shape[0].y()));
  EXPECT_EQ(seq.frames[0].shape[5], Eigen::Vector2d(105, 200));
}

TEST_F(MalformedCsv, BadHeaderIsRefused) {
  auto lines = lines_;
  lines[0].replace(lines[0].find("x_3"), 3, "x_9");
  EXPECT_THAT(WithText(JoinLines(lines)), HasSubstr("track.csv:1: header column 8 is 'x_9', expected 'x_3'"));
  EXPECT_THAT(WithText("frame,timestamp,success\n"), HasSubstr("track.csv:1: header has 3 columns, expected 122"));
  EXPECT_THAT(WithText(""), HasSubstr("track.csv:1: empty file"));
}

// A 58- or 60-point track says how many points it has; the image CSV of `expcap landmarks` says
// what it is (before: only "header has 120 columns, expected 122").
TEST_F(MalformedCsv, WrongPointCountAndImageCsvAreNamed) {
  std::string h58 = "frame,timestamp,confidence,success";
  for (int i = 0; i < 58; ++i) h58 += ",x_" + std::to_string(i);
  for (int i = 0; i < 58; ++i) h58 += ",y_" + std::to_string(i);
  EXPECT_THAT(WithText(h58 + "\n"), HasSubstr("header has 120 columns, i.e. 58 points instead of 59"));
  std::string h60 = "frame,timestamp,confidence,success";
  for (int i = 0; i < 60; ++i) h60 += ",x_" + std::to_string(i);
  for (int i = 0; i < 60; ++i) h60 += ",y_" + std::to_string(i);
  EXPECT_THAT(WithText(h60 + "\n"), HasSubstr("i.e. 60 points instead of 59"));
  std::string image = "image,success";
  for (int i = 0; i < 59; ++i) image += ",x_" + std::to_string(i);
  for (int i = 0; i < 59; ++i) image += ",y_" + std::to_string(i);
  EXPECT_THAT(WithText(image + "\na.png,0" + std::string(118, ',') + "\n"),
              HasSubstr("an image landmarks CSV (image,success,...), not a track CSV"));
}

TEST_F(MalformedCsv, WrongColumnCountAndTruncationAreRefused) {
  auto lines = lines_;
  lines[2] += ",7";
  EXPECT_THAT(WithText(JoinLines(lines)), HasSubstr("track.csv:3: row has 123 columns, expected 122"));
  // Cut in the middle of the last row, as when a writer died.
  const std::string text = JoinLines(lines_);
  EXPECT_THAT(WithText(text.substr(0, text.size() - 400)),
              ::testing::AllOf(HasSubstr("track.csv:4: row has"), HasSubstr("truncated")));
}

TEST_F(MalformedCsv, BadSuccessFrameAndConfidenceAreRefused) {
  EXPECT_THAT(WithField(1, 3, "yes"), HasSubstr("track.csv:2: field success: expected 0 or 1, got 'yes'"));
  EXPECT_THAT(WithField(2, 0, "1.5"), HasSubstr("track.csv:3: field frame: not an integer '1.5'"));
  EXPECT_THAT(WithField(2, 0, "0"), HasSubstr("track.csv:3: field frame: duplicate frame index '0'"));
  EXPECT_THAT(WithField(3, 2, "1.7"), HasSubstr("track.csv:4: field confidence: outside [0, 1] '1.7'"));
  EXPECT_THAT(WithField(3, 1, "x"), HasSubstr("track.csv:4: field timestamp: not a number 'x'"));
}

TEST_F(MalformedCsv, ByteOrderMarkAndCrlfAreAccepted) {
  std::string text = "\xEF\xBB\xBF";
  for (const auto& line : lines_) text += line + "\r\n";
  WriteText(path_, text);
  const ShapeSequence seq = ReadTrackCsv(path_);
  ASSERT_EQ(seq.frames.size(), 3u);
  EXPECT_EQ(seq.frames[2].shape[58], Eigen::Vector2d(158, 202));
}

TEST_F(MalformedCsv, MissingFileAndUnknownExtension) {
  EXPECT_THAT(ErrorOf([&] { ReadTrackCsv(dir_ / "nope.csv"); }), HasSubstr("nope.csv: file not found"));
  WriteText(dir_ / "x.txt", "1 2\n");
  EXPECT_THAT(ErrorOf([&] { ReadAnyPoints(dir_ / "x.txt"); }), HasSubstr("unknown points file type '.txt'"));
  EXPECT_THAT(ErrorOf([&] { WriteAnyPoints(ShapeSequence{}, dir_ / "x.pts"); }),
              HasSubstr("cannot write points file type '.pts'"));
}

TEST(FormatsWriters, RefuseWhatTheReadersWouldRefuse) {
  TempDir dir;
  ShapeSequence seq;
  FrameRecord f;
  f.success = true;  // but the points are NaN
  seq.frames.push_back(f);
  EXPECT_THAT(ErrorOf([&] { WriteTrackCsv(seq, dir / "a.csv"); }),
              HasSubstr("point 0 is not finite in a frame marked successful"));
  EXPECT_FALSE(std::filesystem::exists(dir / "a.csv"));
  seq.frames[0].shape = Shape::Zero();
  seq.frames[0].point_confidence = {0.5};
  EXPECT_THAT(ErrorOf([&] { WriteSequenceJson(seq, dir / "a.json"); }), HasSubstr("point_confidence has 1 values"));
  seq.frames[0].point_confidence.clear();
  seq.frames.push_back(seq.frames[0]);
  EXPECT_THAT(ErrorOf([&] { WriteSequenceJson(seq, dir / "a.json"); }), HasSubstr("duplicate frame index"));
  seq.frames.pop_back();
  EXPECT_THAT(ErrorOf([&] { WriteTrackCsv(seq, dir / "missing-folder" / "a.csv"); }),
              HasSubstr("cannot write"));
}

TEST(FormatsWriters, FailedWriteKeepsTheEarlierFile) {
  TempDir dir;
  ShapeSequence good;
  FrameRecord f;
  f.success = true;
  f.shape = Shape::Zero();
  good.frames.push_back(f);
  WriteSequenceJson(good, dir / "a.json");
  const std::string before = ReadText(dir / "a.json");
  ShapeSequence bad = good;
  bad.meta.settings_json = "{not json";
  EXPECT_THAT(ErrorOf([&] { WriteSequenceJson(bad, dir / "a.json"); }), HasSubstr("settings_json"));
  EXPECT_EQ(ReadText(dir / "a.json"), before);
}

// ---------------------------------------------------------------------------------------------
// Streaming writers

// The whole-document JSON as WriteSequenceJson wrote it before the streaming writers existed
// (all frames built as one nlohmann document, then one frame a line): the reference the streamed
// bytes must equal.
std::string ReferenceJson(const ShapeSequence& seq) {
  using Json = nlohmann::json;
  Json meta = Json::object();
  meta["source"] = seq.meta.source;
  meta["source_sha256"] = seq.meta.source_sha256;
  meta["fps"] = seq.meta.fps;
  meta["width"] = seq.meta.width;
  meta["height"] = seq.meta.height;
  meta["coordinate_frame"] = seq.meta.coordinate_frame;
  meta["generator"] = seq.meta.generator;
  if (!seq.meta.settings_json.empty()) meta["settings"] = Json::parse(seq.meta.settings_json);
  std::string out = "{\n \"format\": \"expcap-shapes\",\n \"version\": 1,\n \"scheme\": \"expcap59\""
                    ",\n \"metadata\": " + meta.dump() + ",\n \"frames\": [";
  for (size_t k = 0; k < seq.frames.size(); ++k) {
    const FrameRecord& f = seq.frames[k];
    Json jf = Json::object();
    jf["frame"] = f.frame_index;
    jf["timestamp"] = f.timestamp_s;
    jf["success"] = f.success;
    jf["confidence"] = f.confidence;
    Json points = Json::array();
    bool any = false;
    for (int i = 0; i < kNumPoints; ++i) {
      Json p = Json::array();
      for (int c = 0; c < 2; ++c) {
        if (std::isfinite(f.shape[i][c])) {
          p.push_back(f.shape[i][c]);
          any = true;
        } else {
          p.push_back(nullptr);
        }
      }
      points.push_back(p);
    }
    jf["points"] = any ? points : Json(nullptr);
    if (!f.point_confidence.empty()) jf["point_confidence"] = f.point_confidence;
    if (f.stabilized_from_image) {
      const Affine2d& a = *f.stabilized_from_image;
      jf["stabilized_from_image"] = {{a(0, 0), a(0, 1), a(0, 2)}, {a(1, 0), a(1, 1), a(1, 2)}};
    }
    out += (k == 0 ? "\n  " : ",\n  ") + jf.dump();
  }
  return out + "\n ]\n}\n";
}

// Files in `dir` (to see that no temporary file is left behind).
std::vector<std::string> FilesIn(const std::filesystem::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

TEST(StreamingWriters, StreamedBytesEqualWholeSequenceWriters) {
  std::mt19937_64 rng(20261212);
  TempDir dir;
  for (int trial = 0; trial < 30; ++trial) {
    const ShapeSequence seq = RandomSequence(rng, /*with_json_extras=*/true);
    WriteSequenceJson(seq, dir / "whole.json");
    WriteTrackCsv(seq, dir / "whole.csv");
    SequenceJsonWriter json(dir / "streamed.json", seq.meta);
    TrackCsvWriter csv(dir / "streamed.csv");
    for (const FrameRecord& f : seq.frames) {
      json.Append(f);
      csv.Append(f);
    }
    EXPECT_EQ(json.frames_written(), static_cast<int64_t>(seq.frames.size()));
    json.Commit();
    csv.Commit();
    const std::string streamed_json = ReadText(dir / "streamed.json");
    ASSERT_EQ(streamed_json, ReadText(dir / "whole.json")) << "trial " << trial;
    ASSERT_EQ(streamed_json, ReferenceJson(seq)) << "trial " << trial;
    ASSERT_EQ(ReadText(dir / "streamed.csv"), ReadText(dir / "whole.csv")) << "trial " << trial;
    ExpectSameFrames(ReadSequenceJson(dir / "streamed.json"), seq);
    ExpectSameFrames(ReadTrackCsv(dir / "streamed.csv"), seq);
  }
  // No frame at all: a valid, empty track.
  ShapeSequence empty;
  SequenceJsonWriter json(dir / "empty.json", empty.meta);
  json.Commit();
  EXPECT_EQ(ReadText(dir / "empty.json"), ReferenceJson(empty));
  EXPECT_TRUE(ReadSequenceJson(dir / "empty.json").frames.empty());
}

TEST(StreamingWriters, UncommittedWriterLeavesTheTargetUntouched) {
  std::mt19937_64 rng(7);
  TempDir dir;
  const ShapeSequence earlier = RandomSequence(rng, true);
  WriteSequenceJson(earlier, dir / "t.json");
  WriteTrackCsv(earlier, dir / "t.csv");
  const std::string json_before = ReadText(dir / "t.json");
  const std::string csv_before = ReadText(dir / "t.csv");
  const std::vector<std::string> files_before = FilesIn(dir.path());
  const ShapeSequence later = RandomSequence(rng, true);
  {
    SequenceJsonWriter json(dir / "t.json", later.meta);
    TrackCsvWriter csv(dir / "t.csv");
    for (const FrameRecord& f : later.frames) {
      json.Append(f);
      csv.Append(f);
    }
    // Destroyed without Commit(): the run failed midway.
  }
  EXPECT_EQ(ReadText(dir / "t.json"), json_before);
  EXPECT_EQ(ReadText(dir / "t.csv"), csv_before);
  EXPECT_EQ(FilesIn(dir.path()), files_before);  // temporary files removed
  // The same when an error unwinds through the writer.
  EXPECT_THROW(
      {
        SequenceJsonWriter json(dir / "t.json", later.meta);
        json.Append(later.frames[0]);
        throw Error("tracking failed");
      },
      Error);
  EXPECT_EQ(ReadText(dir / "t.json"), json_before);
  EXPECT_EQ(FilesIn(dir.path()), files_before);
  // A new target that was never committed does not appear at all.
  { TrackCsvWriter csv(dir / "new.csv"); }
  EXPECT_FALSE(std::filesystem::exists(dir / "new.csv"));
}

TEST(StreamingWriters, InvalidFramesAreRefusedAndNothingOfThemIsWritten) {
  TempDir dir;
  FrameRecord good;
  good.frame_index = 3;
  good.timestamp_s = 0.1;
  good.success = true;
  good.confidence = 1.0;
  good.shape = Shape::Zero();
  SequenceJsonWriter json(dir / "a.json", SequenceMetadata{});
  TrackCsvWriter csv(dir / "a.csv");
  json.Append(good);
  csv.Append(good);

  FrameRecord bad = good;
  bad.frame_index = 4;
  bad.shape[7].x() = kNaN;  // successful frame with a NaN point
  EXPECT_THAT(ErrorOf([&] { json.Append(bad); }),
              HasSubstr("a.json: cannot write frames[1] (frame 4): point 7 is not finite"));
  EXPECT_THAT(ErrorOf([&] { csv.Append(bad); }), HasSubstr("point 7 is not finite"));
  bad = good;  // duplicate of frame 3
  EXPECT_THAT(ErrorOf([&] { json.Append(bad); }), HasSubstr("frames[1] (frame 3): duplicate frame index"));
  EXPECT_THAT(ErrorOf([&] { csv.Append(bad); }), HasSubstr("duplicate frame index"));
  bad.frame_index = -1;
  EXPECT_THAT(ErrorOf([&] { json.Append(bad); }), HasSubstr("negative frame index"));
  bad.frame_index = 5;
  bad.confidence = 1.5;
  EXPECT_THAT(ErrorOf([&] { json.Append(bad); }), HasSubstr("confidence 1.5 outside [0, 1]"));
  bad.confidence = 0.5;
  bad.timestamp_s = std::numeric_limits<double>::infinity();
  EXPECT_THAT(ErrorOf([&] { csv.Append(bad); }), HasSubstr("timestamp is not finite"));
  bad.timestamp_s = 0.2;
  bad.point_confidence = {0.5, 0.5};
  EXPECT_THAT(ErrorOf([&] { json.Append(bad); }), HasSubstr("point_confidence has 2 values"));
  bad.point_confidence.clear();
  bad.stabilized_from_image = IdentityAffine();
  (*bad.stabilized_from_image)(0, 2) = kNaN;
  EXPECT_THAT(ErrorOf([&] { json.Append(bad); }), HasSubstr("stabilized_from_image is not finite"));

  // The refused records left no trace: the file holds exactly the accepted frames, and frame 5
  // (refused above, so never marked as seen) can still be written.
  FrameRecord next = good;
  next.frame_index = 5;
  json.Append(next);
  csv.Append(next);
  json.Commit();
  csv.Commit();
  ShapeSequence expected;
  expected.frames = {good, next};
  EXPECT_EQ(ReadText(dir / "a.json"), ReferenceJson(expected));
  ExpectSameFrames(ReadTrackCsv(dir / "a.csv"), expected);
  EXPECT_THAT(ErrorOf([&] { json.Append(next); }), HasSubstr("after Commit()"));
  EXPECT_THAT(ErrorOf([&] { csv.Commit(); }), HasSubstr("Commit() called twice"));
}

TEST(StreamingWriters, BadMetadataOrFolderIsRefusedBeforeAnyFileExists) {
  TempDir dir;
  SequenceMetadata meta;
  meta.settings_json = "{not json";
  EXPECT_THAT(ErrorOf([&] { SequenceJsonWriter w(dir / "a.json", meta); }), HasSubstr("settings_json"));
  meta = SequenceMetadata{};
  meta.coordinate_frame = "screen";
  EXPECT_THAT(ErrorOf([&] { SequenceJsonWriter w(dir / "a.json", meta); }),
              HasSubstr("unknown coordinate frame 'screen'"));
  meta = SequenceMetadata{};
  meta.scheme = "ibug68";
  EXPECT_THAT(ErrorOf([&] { SequenceJsonWriter w(dir / "a.json", meta); }), HasSubstr("cannot write scheme"));
  EXPECT_THAT(ErrorOf([&] { TrackCsvWriter w(dir / "missing" / "a.csv"); }),
              HasSubstr("folder missing or not writable"));
  EXPECT_TRUE(FilesIn(dir.path()).empty());
}

TEST(StreamingWriters, FrameIndexSetAgreesWithAPlainSet) {
  // Out-of-order, clustered indices exercise every merge of runs.
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int64_t> index(0, 200);
  FrameIndexSet runs;
  std::set<int64_t> plain;
  for (int k = 0; k < 2000; ++k) {
    const int64_t i = index(rng);
    ASSERT_EQ(runs.Contains(i), plain.count(i) == 1) << "index " << i;
    ASSERT_EQ(runs.Insert(i), plain.insert(i).second) << "index " << i;
    ASSERT_TRUE(runs.Contains(i));
  }
  for (int64_t i = -5; i < 210; ++i) EXPECT_EQ(runs.Contains(i), plain.count(i) == 1) << i;
  FrameIndexSet extremes;
  EXPECT_TRUE(extremes.Insert(std::numeric_limits<int64_t>::max()));
  EXPECT_TRUE(extremes.Insert(0));
  EXPECT_FALSE(extremes.Insert(std::numeric_limits<int64_t>::max()));
  EXPECT_FALSE(extremes.Contains(1));
}

// ---------------------------------------------------------------------------------------------
// Malformed JSON

class MalformedJson : public ::testing::Test {
 protected:
  void SetUp() override {
    ShapeSequence seq;
    for (int k = 0; k < 3; ++k) {
      FrameRecord f;
      f.frame_index = 10 + k;
      f.success = true;
      f.confidence = 1.0;
      f.shape = Shape::Zero();
      seq.frames.push_back(f);
    }
    WriteSequenceJson(seq, path_);
    doc_ = nlohmann::json::parse(ReadText(path_));
  }
  std::string With(const nlohmann::json& doc) {
    WriteText(path_, doc.dump());
    return ErrorOf([&] { ReadSequenceJson(path_); });
  }
  TempDir dir_;
  std::filesystem::path path_ = dir_ / "shapes.json";
  nlohmann::json doc_;
};

TEST_F(MalformedJson, WrongFormatVersionOrSchemeIsRefused) {
  auto d = doc_;
  d["format"] = "openface";
  EXPECT_THAT(With(d), HasSubstr("shapes.json: field format: is 'openface', expected \"expcap-shapes\""));
  d = doc_;
  d["version"] = 2;
  EXPECT_THAT(With(d), HasSubstr("field version: file has version 2, written by a newer expcap"));
  d = doc_;
  d["scheme"] = "ibug68";
  EXPECT_THAT(With(d), HasSubstr("field scheme: is 'ibug68', expected \"expcap59\""));
  d = doc_;
  d.erase("frames");
  EXPECT_THAT(With(d), HasSubstr("field frames: missing"));
  d = doc_;
  d["metadata"]["coordinate_frame"] = "screen";
  EXPECT_THAT(With(d), HasSubstr("field metadata.coordinate_frame: unknown coordinate frame 'screen'"));
}

TEST_F(MalformedJson, FrameErrorsNameFrameAndFieldPath) {
  auto d = doc_;
  d["frames"][1]["points"].erase(58);
  EXPECT_THAT(With(d), HasSubstr("shapes.json: frames[1] (frame 11): field points: has 58 points, expected 59"));
  d = doc_;
  d["frames"][2]["points"][7][1] = "12";
  EXPECT_THAT(With(d), HasSubstr("frames[2] (frame 12): field points[7][1]: expected a number, got string"));
  d = doc_;
  d["frames"][0]["points"][3] = nullptr;
  EXPECT_THAT(With(d), HasSubstr("frames[0] (frame 10): field points[3]: null point in a frame marked successful"));
  d = doc_;
  d["frames"][0].erase("timestamp");
  EXPECT_THAT(With(d), HasSubstr("frames[0] (frame 10): field timestamp: missing"));
  d = doc_;
  d["frames"][1]["success"] = 1;
  EXPECT_THAT(With(d), HasSubstr("frames[1] (frame 11): field success: expected true or false"));
  d = doc_;
  d["frames"][1]["frame"] = 10;
  EXPECT_THAT(With(d), HasSubstr("frames[1]: field frame: duplicate frame index 10"));
  d = doc_;
  d["frames"][2]["stabilized_from_image"] = {{1, 0}, {0, 1}};
  EXPECT_THAT(With(d), HasSubstr("frames[2] (frame 12): field stabilized_from_image: expected [[a,b,c],[d,e,f]]"));
}

TEST_F(MalformedJson, UnsuccessfulFrameMayHaveNullPoints) {
  auto d = doc_;
  d["frames"][1]["success"] = false;
  d["frames"][1]["points"] = nullptr;
  d["frames"][2]["success"] = false;
  d["frames"][2]["points"][4] = nullptr;
  d["frames"][2]["points"][5][0] = nullptr;
  WriteText(path_, d.dump());
  const ShapeSequence seq = ReadSequenceJson(path_);
  EXPECT_TRUE(std::isnan(seq.frames[1].shape[0].x()));
  EXPECT_TRUE(std::isnan(seq.frames[2].shape[4].y()));
  EXPECT_TRUE(std::isnan(seq.frames[2].shape[5].x()));
  EXPECT_EQ(seq.frames[2].shape[5].y(), 0.0);
}

TEST_F(MalformedJson, TruncatedOrNotJsonIsRefused) {
  const std::string text = ReadText(path_);
  WriteText(path_, text.substr(0, text.size() / 2));
  EXPECT_THAT(ErrorOf([&] { ReadSequenceJson(path_); }),
              ::testing::AllOf(HasSubstr("shapes.json: not valid JSON"), HasSubstr("line")));
  WriteText(path_, "[1,2]");
  EXPECT_THAT(ErrorOf([&] { ReadSequenceJson(path_); }), HasSubstr("expected an object"));
}

// ---------------------------------------------------------------------------------------------
// Malformed .pts

std::string PtsText(int n, int listed) {
  std::string t = "version: 1\nn_points: " + std::to_string(n) + "\n{\n";
  for (int i = 0; i < listed; ++i) t += std::to_string(10 + i) + ".5 " + std::to_string(20 + i) + "\n";
  return t + "}\n";
}

TEST(MalformedPts, CountsAndNumbersAreChecked) {
  TempDir dir;
  const auto p = dir / "face.pts";
  auto error = [&](const std::string& text) {
    WriteText(p, text);
    return ErrorOf([&] { ReadPts(p); });
  };
  EXPECT_THAT(error(PtsText(68, 67)), HasSubstr("face.pts:71: n_points says 68 but the list has 67 points"));
  EXPECT_THAT(error(PtsText(67, 68)), HasSubstr("face.pts:71: more points than n_points 67"));
  EXPECT_THAT(error(PtsText(57, 57)), HasSubstr("field n_points: 57 points, expected 68 (iBUG) or 59"));
  std::string bad = PtsText(68, 68);
  bad.replace(bad.find("15.5 25"), 7, "15.5 2x5");
  EXPECT_THAT(error(bad), HasSubstr("face.pts:9: point 5 y: not a number '2x5'"));
  bad = PtsText(68, 68);
  bad.replace(bad.find("15.5 25"), 7, "nan 25");
  EXPECT_THAT(error(bad), HasSubstr("face.pts:9: point 5 x: not finite 'nan'"));
  bad = PtsText(68, 68);
  bad.replace(bad.find("15.5 25"), 7, "15.5");
  EXPECT_THAT(error(bad), HasSubstr("face.pts:9: point 5: expected \"x y\", got '15.5'"));
  const std::string good = PtsText(68, 68);
  EXPECT_THAT(error(good.substr(0, good.size() - 2)), HasSubstr("truncated: 68 of 68 points and no closing"));
  EXPECT_THAT(error("n_points: 68\n{\n}\n"), HasSubstr("face.pts:2: field version: missing"));
  EXPECT_THAT(error("version: 1\n{\n}\n"), HasSubstr("face.pts:2: field n_points: missing"));
  EXPECT_THAT(error("version: 1\nn_points: many\n{\n}\n"), HasSubstr("face.pts:2: field n_points: not a positive integer 'many'"));
  EXPECT_THAT(error(""), HasSubstr("truncated"));
  EXPECT_THAT(error(good + "garbage\n"), HasSubstr("unexpected text after \"}\""));
  // Raw reading takes any count, and tolerates "version: 1.0", CRLF and no final line break.
  WriteText(p, "version: 1.0\r\nn_points:  3\r\n{\r\n1 2\r\n3 4\r\n5 6\r\n}");
  const auto raw = ReadPtsRaw(p);
  ASSERT_EQ(raw.size(), 3u);
  EXPECT_EQ(raw[2], Eigen::Vector2d(5, 6));
}

// ---------------------------------------------------------------------------------------------
// Real annotations (shared/data/shapes)

TEST(RealShapes, AllLfpwPtsFilesReadWithPlausibleGeometry) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/lfpw_train_68pt");
  const auto dir = SharedDataDir() / "shapes/lfpw_train_68pt";
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".pts") continue;
    ++count;
    SCOPED_TRACE(entry.path().filename().string());
    const Shape s = ReadPts(entry.path());
    ASSERT_TRUE(s.AllFinite());
    const double iod = s.InterOcularDistance();
    EXPECT_GT(iod, 10.0);
    // Image-left eye's outer corner is left of the image-right eye's outer corner.
    EXPECT_LT(s[kOuterEyeCornerLeft].x(), s[kOuterEyeCornerRight].x());
    EXPECT_LT(s[kInnerEyeCornerLeft].x(), s[kInnerEyeCornerRight].x());
    // The eyes are inside the outer corners, the mouth corners left-to-right.
    EXPECT_LT(s[kOuterEyeCornerLeft].x(), s[kInnerEyeCornerLeft].x());
    EXPECT_LT(s[kMouthCornerLeft].x(), s[kMouthCornerRight].x());
    // Top to bottom (image y grows downwards): eyes, nose bottom, mouth centre, chin.
    const auto arr = s.ArrangementPoints();
    const double eyes_y = 0.5 * (arr[static_cast<size_t>(ArrangementPoint::kEyeLeft)].y() +
                                 arr[static_cast<size_t>(ArrangementPoint::kEyeRight)].y());
    const double brows_y = 0.5 * (arr[static_cast<size_t>(ArrangementPoint::kBrowLeft)].y() +
                                  arr[static_cast<size_t>(ArrangementPoint::kBrowRight)].y());
    EXPECT_LT(brows_y, eyes_y);
    EXPECT_LT(eyes_y, s[kNoseBottom].y());
    EXPECT_LT(s[kNoseBottom].y(), arr[static_cast<size_t>(ArrangementPoint::kMouth)].y());
    EXPECT_LT(arr[static_cast<size_t>(ArrangementPoint::kMouth)].y(), s[kChin].y());
    // Face width (jaw ends) is a few IODs, not wildly off.
    const double face_width = (s[0] - s[16]).norm();
    EXPECT_GT(face_width / iod, 1.0);
    EXPECT_LT(face_width / iod, 3.0);
  }
  EXPECT_EQ(count, 811);
}

// The 300-VW frames have both a .pts file and a COCO-style JSON entry (68 keypoints as
// x, y, visibility triples) for the same frame: both must give the same 59 points.
std::vector<Eigen::Vector2d> CocoKeypoints(const nlohmann::json& annotation) {
  const auto& kp = annotation.at("keypoints");
  std::vector<Eigen::Vector2d> out;
  for (size_t i = 0; i + 2 < kp.size(); i += 3) out.emplace_back(kp[i].get<double>(), kp[i + 1].get<double>());
  return out;
}

TEST(RealShapes, Fixtures300vwPtsAndJsonMapToTheSame59Points) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/300vw-300w-frames/300vw");
  const auto root = SharedDataDir() / "shapes/300vw-300w-frames/300vw";
  const auto doc = nlohmann::json::parse(ReadText(root / "anno_300vw.json"));
  int matched = 0;
  for (const auto& image : doc.at("images")) {
    std::string name = image.at("file_name").get<std::string>();  // "001/imgs/000006.jpg"
    name.replace(name.find("/imgs/"), 6, "/annot/");
    name.replace(name.rfind(".jpg"), 4, ".pts");
    SCOPED_TRACE(name);
    const Shape from_pts = ReadPts(root / name);
    for (const auto& ann : doc.at("annotations")) {
      if (ann.at("image_id") != image.at("id")) continue;
      const auto kp = CocoKeypoints(ann);
      ASSERT_EQ(kp.size(), 68u);
      const Shape from_json = ShapeFromIbug68(kp);
      for (int i = 0; i < kNumPoints; ++i) {
        EXPECT_NEAR((from_json[i] - from_pts[i]).norm(), 0.0, 1e-3) << "point " << i;
      }
      // Point 28 is iBUG 29 (the second bridge point, iBUG 28, is dropped).
      EXPECT_EQ(from_json[28], kp[29]);
      EXPECT_EQ(from_json[58], kp[59]);
      const double w = image.at("width").get<double>(), h = image.at("height").get<double>();
      for (int i = 0; i < kNumPoints; ++i) {
        EXPECT_TRUE(from_pts[i].x() >= 0 && from_pts[i].x() < w && from_pts[i].y() >= 0 &&
                    from_pts[i].y() < h);
      }
      ++matched;
    }
  }
  EXPECT_EQ(matched, 3);
  // The fourth frame, 401/000731, has only a .pts (written "version: 1.0"): it reads too, and
  // the face is where its neighbour frame 000732 is (consecutive frames).
  const Shape a = ReadPts(root / "401/annot/000731.pts");
  const Shape b = ReadPts(root / "401/annot/000732.pts");
  EXPECT_LT(NormalizedMeanError(a, b), 0.2);
}

TEST(RealShapes, Fixtures300wJsonMapsToPlausible59Points) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/300vw-300w-frames/300w");
  const auto doc = nlohmann::json::parse(
      ReadText(SharedDataDir() / "shapes/300vw-300w-frames/300w/test_300w.json"));
  ASSERT_EQ(doc.at("annotations").size(), 2u);
  for (const auto& ann : doc.at("annotations")) {
    const Shape s = ShapeFromIbug68(CocoKeypoints(ann));
    ASSERT_TRUE(s.AllFinite());
    EXPECT_LT(s[kOuterEyeCornerLeft].x(), s[kOuterEyeCornerRight].x());
    EXPECT_LT(s[kOuterEyeCornerLeft].y(), s[kNoseBottom].y());
    EXPECT_LT(s[kNoseBottom].y(), s[kLowerLipBottom].y());
    // All points inside the annotated bounding box [x, y, w, h] (with a small margin).
    const auto& bbox = ann.at("bbox");
    const double x0 = bbox[0].get<double>(), y0 = bbox[1].get<double>();
    const double x1 = x0 + bbox[2].get<double>(), y1 = y0 + bbox[3].get<double>();
    for (int i = 0; i < kNumPoints; ++i) {
      EXPECT_GE(s[i].x(), x0 - 2);
      EXPECT_LE(s[i].x(), x1 + 2);
      EXPECT_GE(s[i].y(), y0 - 2);
      EXPECT_LE(s[i].y(), y1 + 2);
    }
  }
}

}  // namespace
}  // namespace expcap::landmarks
