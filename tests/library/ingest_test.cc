// From input files to entries and averages, on synthetic people with known ground truth
// (expcap::samples): normalisation makes entries independent of head pose, and an average put
// onto another person's face lands near that person's real expression.
#include "expcap/library/ingest.h"

#include <fstream>

#include <gtest/gtest.h>

#include "expcap/averaging/retarget.h"
#include "expcap/base/sha256.h"
#include "expcap/base/error.h"
#include "expcap/landmarks/formats.h"
#include "expcap/normalize/motion.h"
#include "library_test_util.h"
#include "test_support.h"

namespace expcap::library {
namespace {

using samples::Expression;
using testing::ImageFromFace;
using testing::SyntheticTrack;
using testing::TrueShapeInImage;

IngestOptions Options(const std::string& expression, const std::string& person) {
  IngestOptions o;
  o.expression = expression;
  o.person = person;
  return o;
}

double MaxDifference(const Entry& a, const Entry& b) {
  double worst = 0;
  for (size_t k = 0; k < a.displacement.size(); ++k) {
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      worst = std::max(worst, (a.displacement[k][i] - b.displacement[k][i]).norm());
    }
  }
  return worst;
}

TEST(Ingest, EntryDoesNotDependOnHeadPose) {
  expcap::testing::TempDir dir;
  const samples::Person person = samples::MakePerson(3, 42);
  landmarks::WriteSequenceJson(SyntheticTrack(person, Expression::kHappiness, 15, ImageFromFace(0, 1.0, 320, 240)),
                               dir / "a.json");
  landmarks::WriteTrackCsv(SyntheticTrack(person, Expression::kHappiness, 15, ImageFromFace(17, 1.6, 100, 400)),
                           dir / "b.csv");
  const Entry a = EntryFromFile(dir / "a.json", Options("happiness", "p3"));
  const Entry b = EntryFromFile(dir / "b.csv", Options("happiness", "p3"));
  ASSERT_EQ(a.num_frames(), 15);
  ASSERT_EQ(b.num_frames(), 15);
  EXPECT_LT(MaxDifference(a, b), 1e-6);  // CSV keeps ~1e-9 px; canonical units ~ 1/100 px
  // Frame 0 is the neutral: no displacement. The apex moves the mouth corners clearly.
  double first = 0, apex = 0;
  for (int i = 0; i < landmarks::kNumPoints; ++i) first = std::max(first, a.displacement[0][i].norm());
  apex = a.displacement[static_cast<size_t>(a.apex_index)][landmarks::kMouthCornerLeft].norm();
  EXPECT_LT(first, 1e-9);
  EXPECT_GT(apex, 0.02);  // > 2% of the IOD
  EXPECT_EQ(a.apex_index, 14);
  EXPECT_EQ(a.provenance.input_kind, "track");
  EXPECT_EQ(a.provenance.input_sha256.size(), 64u);
  EXPECT_EQ(a.provenance.video, "synthetic-person-3.mp4");
  EXPECT_EQ(a.provenance.normalization, "triangle");
}

TEST(Ingest, TwoFramesAreEnoughAndRangesAndNeutralsAreHonoured) {
  expcap::testing::TempDir dir;
  const samples::Person person = samples::MakePerson(1, 7);
  landmarks::ShapeSequence track = SyntheticTrack(person, Expression::kSurprise, 2, ImageFromFace(5, 1.2, 300, 200));
  landmarks::WriteTrackCsv(track, dir / "two.csv");
  const Entry two = EntryFromFile(dir / "two.csv", Options("surprise", "p1"));
  EXPECT_EQ(two.num_frames(), 2);
  EXPECT_EQ(two.apex_index, 1);

  landmarks::WriteTrackCsv(SyntheticTrack(person, Expression::kSurprise, 30, ImageFromFace(0, 1, 320, 240)),
                           dir / "long.csv");
  IngestOptions o = Options("surprise", "p1");
  o.frames = std::make_pair<int64_t, int64_t>(10, 19);
  o.motion.neutral.rule = normalize::NeutralRule::kFrame;
  o.motion.neutral.frame = 5;
  const Entry part = EntryFromFile(dir / "long.csv", o);
  EXPECT_EQ(part.num_frames(), 10);
  EXPECT_EQ(part.frame_indices.front(), 10);
  EXPECT_EQ(part.frame_indices.back(), 19);
  EXPECT_EQ(part.provenance.neutral_frame, 5);
  EXPECT_EQ(part.provenance.neutral_rule, "frame");
  EXPECT_EQ(part.provenance.first_frame, 10);
  EXPECT_EQ(part.provenance.last_frame, 19);

  // A CSV names no video; --video supplies it, hashed.
  std::ofstream(dir / "clip.mp4") << "stand-in bytes of a video";
  IngestOptions with_video = Options("surprise", "p1");
  with_video.video = IngestOptions::Recording{dir / "clip.mp4", 30.0, 640, 360};
  const Entry e = EntryFromFile(dir / "two.csv", with_video);
  EXPECT_EQ(e.provenance.video, (dir / "clip.mp4").string());
  EXPECT_EQ(e.provenance.video_sha256, Sha256Hex("stand-in bytes of a video"));
  EXPECT_EQ(e.provenance.video_fps, 30.0);
  EXPECT_EQ(e.provenance.video_width, 640);
  with_video.video->path = dir / "absent.mp4";
  EXPECT_THROW(EntryFromFile(dir / "two.csv", with_video), Error);
}

TEST(Ingest, MotionFileGivesTheSameEntryAsItsTrack) {
  expcap::testing::TempDir dir;
  const samples::Person person = samples::MakePerson(2, 9);
  const landmarks::ShapeSequence track = SyntheticTrack(person, Expression::kAnger, 12, ImageFromFace(-8, 0.9, 250, 260));
  landmarks::WriteTrackCsv(track, dir / "t.csv");
  normalize::Motion motion = normalize::ComputeMotion(landmarks::ReadTrackCsv(dir / "t.csv"),
                                                      IngestOptions::DefaultMotionOptions());
  normalize::WriteMotionJson(motion, dir / "t.motion.json");
  const Entry from_track = EntryFromFile(dir / "t.csv", Options("anger", "p2"));
  const Entry from_motion = EntryFromFile(dir / "t.motion.json", Options("anger", "p2"));
  EXPECT_EQ(from_motion.provenance.input_kind, "motion");
  ASSERT_EQ(from_motion.num_frames(), from_track.num_frames());
  EXPECT_LT(MaxDifference(from_track, from_motion), 1e-12);
  // A motion file's neutral is fixed: asking for another one is an error.
  IngestOptions o = Options("anger", "p2");
  o.motion.neutral.rule = normalize::NeutralRule::kAuto;
  EXPECT_THROW(EntryFromFile(dir / "t.motion.json", o), Error);
}

TEST(Ingest, BadInputIsRefusedWithAClearError) {
  expcap::testing::TempDir dir;
  const samples::Person person = samples::MakePerson(4, 11);
  landmarks::ShapeSequence track = SyntheticTrack(person, Expression::kFear, 6, ImageFromFace(0, 1, 320, 240));
  landmarks::WriteTrackCsv(track, dir / "ok.csv");
  auto expect_error = [&](const std::filesystem::path& p, const IngestOptions& o, const std::string& part) {
    try {
      EntryFromFile(p, o);
      ADD_FAILURE() << p << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect_error(dir / "absent.csv", Options("fear", "p4"), "absent.csv");
  std::ofstream(dir / "text.csv") << "hello, world\n";
  expect_error(dir / "text.csv", Options("fear", "p4"), "text.csv");
  landmarks::ShapeSequence one = track;
  one.frames.resize(1);
  landmarks::WriteTrackCsv(one, dir / "one.csv");
  expect_error(dir / "one.csv", Options("fear", "p4"), "one.csv");
  IngestOptions outside = Options("fear", "p4");
  outside.frames = std::make_pair<int64_t, int64_t>(50, 60);
  expect_error(dir / "ok.csv", outside, "--frames 50:60");
  IngestOptions nameless = Options("", "p4");
  expect_error(dir / "ok.csv", nameless, "--expression");
  // A successful frame (row of frame 3) with a NaN point x_20 (CSV column 4 + 20).
  {
    std::ifstream in(dir / "ok.csv");
    std::ofstream out(dir / "nan.csv");
    std::string line;
    for (int row = 0; std::getline(in, line); ++row) {
      if (row == 4) {
        size_t start = 0;
        for (int c = 0; c < 24; ++c) start = line.find(',', start) + 1;
        line = line.substr(0, start) + "nan" + line.substr(line.find(',', start));
      }
      out << line << "\n";
    }
  }
  EXPECT_THROW(EntryFromFile(dir / "nan.csv", Options("fear", "p4")), Error);
}

// The reason averages exist (paper 6.2): the average happiness of five people, put onto a sixth
// person's neutral face, lands closer to that person's real happiness than their neutral face.
TEST(Ingest, AverageRetargetedOntoAnotherPersonApproachesTheirRealExpression) {
  expcap::testing::TempDir dir;
  LibraryOptions lo;
  lo.create_if_missing = true;
  Library lib(dir / "lib.sqlite", lo);
  for (int id = 1; id <= 5; ++id) {
    const samples::Person p = samples::MakePerson(id, 1000 + id);
    const auto file = dir / ("p" + std::to_string(id) + ".csv");
    landmarks::WriteTrackCsv(SyntheticTrack(p, Expression::kHappiness, 10 + 3 * id,
                                            ImageFromFace(4.0 * id - 10, 0.8 + 0.1 * id, 300, 250)),
                             file);
    lib.Add(EntryFromFile(file, Options("happiness", "p" + std::to_string(id))));
  }
  averaging::AverageOptions ao;
  ao.num_frames = 15;
  const StoredAverage avg = BuildAverage(lib, "happiness", ao);
  ASSERT_EQ(avg.expression.contributors.size(), 5u);
  ASSERT_EQ(avg.entry_ids.size(), 5u);
  EXPECT_EQ(avg.expression.num_frames(), 15);

  const samples::Person target = samples::MakePerson(0, 999);
  const landmarks::Affine2d pose = ImageFromFace(12, 1.3, 330, 210);
  const landmarks::Shape neutral = TrueShapeInImage(target, Expression::kHappiness, 0.0, pose);
  const landmarks::Shape real_apex = TrueShapeInImage(target, Expression::kHappiness, 1.0, pose);
  const landmarks::ShapeSequence out = averaging::Retarget(avg.expression, neutral, {});
  ASSERT_EQ(out.frames.size(), 15u);
  const landmarks::Shape& retargeted_apex = out.frames.back().shape;
  const double nme_retargeted = landmarks::NormalizedMeanError(retargeted_apex, real_apex);
  const double nme_neutral = landmarks::NormalizedMeanError(neutral, real_apex);
  RecordProperty("nme_retargeted", std::to_string(nme_retargeted));
  RecordProperty("nme_neutral", std::to_string(nme_neutral));
  EXPECT_LT(nme_retargeted, 0.6 * nme_neutral)
      << "retargeted " << nme_retargeted << " vs neutral " << nme_neutral;
  // Frame 0 is the target's own neutral.
  EXPECT_LT(landmarks::NormalizedMeanError(out.frames.front().shape, neutral), 1e-3);
}

}  // namespace
}  // namespace expcap::library
