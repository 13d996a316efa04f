// The sequencing rules of paper 5.2 (3) on the mora-timing model, and the blending between cues.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "expcap/samples/synthetic.h"
#include "expcap/speech/sequence.h"
#include "expcap/speech/text.h"

namespace expcap::speech {
namespace {

std::vector<MouthCue> CuesOf(std::string_view kana, SequenceOptions o = {}) {
  o.min_closure_s = 0;  // the rules themselves; the minimum closure is tested below
  return MouthCues(TimeMorae(KanaToMorae(kana)), o);
}

std::string Values(const std::vector<MouthCue>& cues) {
  std::string out;
  for (const auto& c : cues) out += (out.empty() ? "" : " ") + std::string(VisemeName(c.value));
  return out;
}

TEST(Cues, ConsonantTakesTheFollowingVowel) {
  // k, s, t, n, h: the shape of the vowel after them, so "かさ" is one long 'a'.
  EXPECT_EQ(Values(CuesOf("かさ")), "rest a rest");
  EXPECT_EQ(Values(CuesOf("きこ")), "rest i o rest");
  const auto cues = CuesOf("きこ");
  const auto ph = TimeMorae(KanaToMorae("きこ"));
  EXPECT_DOUBLE_EQ(cues[2].start_s, ph[2].start_s);  // 'o' starts with k, not with o
}

TEST(Cues, LabialsCloseTheLipsFirst) {
  EXPECT_EQ(Values(CuesOf("あま")), "rest a closed a rest");
  EXPECT_EQ(Values(CuesOf("ぱぴぷ")), "rest closed a closed i closed u rest");
  EXPECT_EQ(Values(CuesOf("ばか")), "rest closed a rest");
  const auto ph = TimeMorae(KanaToMorae("あま"));
  const auto cues = CuesOf("あま");
  EXPECT_DOUBLE_EQ(cues[2].start_s, ph[1].start_s);
  EXPECT_DOUBLE_EQ(cues[2].end_s, ph[1].end_s);
}

TEST(Cues, NasalBeforeALabialClosesThroughIt) {
  // さんぽ: N and p are one closure.
  const auto ph = TimeMorae(KanaToMorae("さんぽ"));
  const auto cues = CuesOf("さんぽ");
  EXPECT_EQ(Values(cues), "rest a closed o rest");
  EXPECT_DOUBLE_EQ(cues[2].start_s, ph[2].start_s);  // from N's start
  EXPECT_DOUBLE_EQ(cues[2].end_s, ph[3].end_s);      // to p's end
}

TEST(Cues, NasalElsewhereClosesForAWhileThenShowsWhatFollows) {
  SequenceOptions o;
  o.nasal_closed_fraction = 0.5;
  const auto ph = TimeMorae(KanaToMorae("ほんと"));
  const auto cues = CuesOf("ほんと", o);
  EXPECT_EQ(Values(cues), "rest o closed o rest");
  EXPECT_DOUBLE_EQ(cues[2].end_s, 0.5 * (ph[2].start_s + ph[2].end_s));
  // At the end of an utterance N closes, then rests.
  EXPECT_EQ(Values(CuesOf("ほん")), "rest o closed rest");
}

TEST(Cues, SokuonHoldsThePreviousShapeForAWhile) {
  SequenceOptions o;
  o.sokuon_hold_fraction = 0.6;
  const auto ph = TimeMorae(KanaToMorae("きって"));  // k i Q t e
  const auto cues = CuesOf("きって", o);
  EXPECT_EQ(Values(cues), "rest i e rest");
  EXPECT_NEAR(cues[1].end_s, ph[2].start_s + 0.6 * (ph[2].end_s - ph[2].start_s), 1e-12);
  // Before a labial: hold, then close.
  EXPECT_EQ(Values(CuesOf("らっぱ")), "rest a closed a rest");
}

TEST(Cues, PausesRestAndCuesAreContiguous) {
  const auto cues = CuesOf("あ、い。");
  EXPECT_EQ(Values(cues), "rest a rest i rest");
  EXPECT_DOUBLE_EQ(cues.front().start_s, 0.0);
  for (size_t k = 1; k < cues.size(); ++k) EXPECT_DOUBLE_EQ(cues[k].start_s, cues[k - 1].end_s);
}

TEST(Cues, ShortLabialClosuresGrowIntoTheirNeighbours) {
  SequenceOptions o;
  o.min_closure_s = 0.1;
  MoraTimingOptions fast;
  fast.morae_per_second = 12;  // p lasts 0.35 / 12 = 29 ms
  const auto ph = TimeMorae(KanaToMorae("あぱあ"), fast);
  const auto cues = MouthCues(ph, o);
  ASSERT_EQ(Values(cues), "rest a closed a rest");
  EXPECT_GT(cues[2].end_s - cues[2].start_s, 0.04);
  // Each neighbouring vowel keeps its middle.
  EXPECT_LT(cues[1].start_s, 0.5 * (ph[0].start_s + ph[0].end_s));
  EXPECT_GT(cues[1].end_s, 0.5 * (ph[0].start_s + ph[0].end_s));
  EXPECT_LT(cues[3].start_s, 0.5 * (ph[2].start_s + ph[2].end_s));
}

TEST(Blend, NoPoppingAndEveryCueShowsItsShape) {
  const landmarks::Shape face = samples::MeanNeutralShape() * 100.0;
  std::vector<landmarks::Shape> pop;
  for (int k = 0; k < 20; ++k) pop.push_back(samples::MakePerson(k, 3).neutral_in_face);
  const MouthModel model(face, MouthPopulationOf(pop, "generated"));
  const SequenceOptions o;
  const auto cues = MouthCues(TimeMorae(KanaToMorae("さんぽにいきましょう。")), o);
  // The largest change of any point between two shapes, and per millisecond along the sequence.
  double largest_jump = 0;
  landmarks::Shape prev = ShapeAt(model, cues, 0, o);
  for (double t = 0.001; t < cues.back().end_s; t += 0.001) {
    const landmarks::Shape s = ShapeAt(model, cues, t, o);
    for (int k = 0; k < landmarks::kNumPoints; ++k) largest_jump = std::max(largest_jump, (s[k] - prev[k]).norm());
    prev = s;
  }
  const double a_gap = MeasureOpening(model.Shape(Viseme::kA), face);
  // A smooth step over at least 2 h ms moves at most 1.5 / (2 h) of the way per ms.
  EXPECT_LT(largest_jump, 0.25 * a_gap);
  for (const auto& c : cues) {
    const landmarks::Shape mid = ShapeAt(model, cues, 0.5 * (c.start_s + c.end_s), o);
    for (int k = 0; k < landmarks::kNumPoints; ++k) EXPECT_LT((mid[k] - model.Shape(c.value)[k]).norm(), 1e-9);
  }
  const auto frames = Animate(model, cues, 30, o);
  EXPECT_EQ(frames.size(), static_cast<size_t>(std::ceil(cues.back().end_s * 30 - 1e-9)));
  EXPECT_THROW(Animate(model, cues, 0, o), Error);
}

}  // namespace
}  // namespace expcap::speech
