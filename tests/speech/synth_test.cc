// espeak-ng synthesis, the alignment of the text's phonemes to its phoneme events, and the mouth
// following the audio: closed at every labial, open at every open vowel.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "expcap/caricature/caricature.h"
#include "expcap/samples/synthetic.h"
#include "expcap/speech/population.h"
#include "expcap/speech/sequence.h"
#include "expcap/speech/synth.h"
#include "expcap/speech/text.h"
#include "expcap/speech/timing.h"

namespace expcap::speech {
namespace {

constexpr const char* kSentence = "こんにちは、パンを食べます。みんなでまめをもらいました。さっぽろはさむい。";

int Morae(const Reading& r) {
  int n = 0;
  for (const auto& m : r.morae) n += m.kind != MoraKind::kPause;
  return n;
}

TEST(Synth, JapaneseVoiceGivesAudioAndPhonemeEvents) {
  const Reading r = ReadText("こんにちは");
  const Synthesis s = Synthesize(MoraeToKana(r.morae));
  EXPECT_EQ(s.sample_rate, 22050);
  EXPECT_GT(s.duration_s(), 0.4);
  EXPECT_LT(s.duration_s(), 2.0);
  std::string said;
  double last = -1;
  for (const auto& e : s.events) {
    if (e.type != SynthEvent::Type::kPhoneme) continue;
    said += e.phoneme;
    EXPECT_GE(e.time_s, last);  // in audio order
    last = e.time_s;
  }
  EXPECT_EQ(said.substr(0, 5), "konni");
  // Not silent: the RMS over the speech is well above zero.
  double sum = 0;
  for (int16_t x : s.samples) sum += static_cast<double>(x) * x;
  EXPECT_GT(std::sqrt(sum / static_cast<double>(s.samples.size())), 300.0);
}

TEST(Synth, RefusesAnUnknownVoice) {
  SynthOptions o;
  o.voice = "no-such-voice";
  EXPECT_THROW(Synthesize("あ", o), Error);
  o = {};
  o.morae_per_second = 100;
  EXPECT_THROW(Synthesize("あ", o), Error);
}

TEST(Synth, SpeaksAtTheAskedMoraRate) {
  const Reading r = ReadText(kSentence);
  for (double rate : {5.0, 7.5, 10.0}) {
    SynthOptions o;
    o.morae_per_second = rate;
    const Synthesis s = Synthesize(MoraeToKana(r.morae), o);
    double speech = 0;
    for (const auto& p : AlignToSynthesis(TimeMorae(r.morae), s)) {
      if (p.kind != PhonemeKind::kPause) speech += p.end_s - p.start_s;
    }
    const double measured = Morae(r) / speech;
    EXPECT_NEAR(measured / rate, 1.0, 0.15) << "asked " << rate << " morae/s, got " << measured;
  }
}

TEST(Align, EveryPhonemeGetsATimeInOrderInsideTheAudio) {
  const Reading r = ReadText(kSentence);
  const Synthesis s = Synthesize(MoraeToKana(r.morae));
  const auto model = TimeMorae(r.morae);
  const auto a = AlignToSynthesis(model, s);
  ASSERT_EQ(a.size(), model.size());
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].symbol, model[k].symbol);
    EXPECT_GE(a[k].end_s, a[k].start_s);
    EXPECT_LE(a[k].end_s, s.duration_s() + 1e-9);
    if (k > 0) {
      EXPECT_DOUBLE_EQ(a[k].start_s, a[k - 1].end_s);
    }
  }
  // The labials line up with espeak's own p, b, m events (within 1 ms: the same event).
  std::vector<double> espeak_labials, text_labials;
  for (const auto& e : s.events) {
    if (e.type == SynthEvent::Type::kPhoneme && (e.phoneme == "p" || e.phoneme == "b" || e.phoneme == "m")) {
      espeak_labials.push_back(e.time_s);
    }
  }
  for (const auto& p : a) {
    if (p.kind == PhonemeKind::kConsonant && IsLabial(p.symbol)) text_labials.push_back(p.start_s);
  }
  ASSERT_EQ(text_labials.size(), espeak_labials.size());
  for (size_t k = 0; k < text_labials.size(); ++k) EXPECT_NEAR(text_labials[k], espeak_labials[k], 1e-3);
}

// For the mean face (against generated people) and for a caricature (a generated person at the
// default intensities, against the shipped population there): at every p, b, m the lips are closed
// (opening below 5 % of the closed width) at the labial's midpoint in the audio and on a 25 fps
// frame; the mouth never closes during an open vowel a, e, o: over the vowel's whole span (1 ms
// steps) the times with the lips apart are one interval holding its midpoint (they may meet a
// closure only at the vowel's ends, where the shapes blend), and they cover at least half of it.
TEST(MouthFollowsAudio, LipsClosedAtEveryLabialAndOpenAtEveryOpenVowel) {
  std::vector<landmarks::Shape> population;
  for (int k = 0; k < 40; ++k) population.push_back(samples::MakePerson(k, 7).neutral_in_face);
  const caricature::CaricatureOptions co;
  const caricature::Caricature car =
      caricature::MakeCaricature(samples::MakePerson(3, 7).neutral_in_face, caricature::DefaultEigenspace(), co);
  ASSERT_TRUE(car.adjustment.ok());
  struct Case {
    const char* name;
    landmarks::Shape face;
    MouthPopulation population;
  };
  const std::vector<Case> cases = {
      {"mean face", samples::MeanNeutralShape() * 100.0, MouthPopulationOf(population, "generated")},
      {"caricature", car.in_image, PopulationAt(DefaultMouthPopulationTable(), co.shape, co.arrangement)}};
  const Reading r = ReadText(kSentence);
  const Synthesis s = Synthesize(MoraeToKana(r.morae));
  const auto phonemes = AlignToSynthesis(TimeMorae(r.morae), s);
  const SequenceOptions so;
  const auto cues = MouthCues(phonemes, so);
  const double fps = 25;
  for (const Case& c : cases) {
    const MouthModel model(c.face, c.population);
    const landmarks::Shape& face = model.Shape(Viseme::kClosed);
    const double width = model.closed().width;
    const auto frames = Animate(model, cues, fps, so);
    int labials = 0, open_vowels = 0;
    double least_open_share = 1;
    for (const auto& p : phonemes) {
      const double mid = 0.5 * (p.start_s + p.end_s);
      const double opening = MeasureOpening(ShapeAt(model, cues, mid, so), face);
      if (p.kind == PhonemeKind::kConsonant && IsLabial(p.symbol)) {
        ++labials;
        EXPECT_LT(opening, 0.05 * width) << c.name << " " << p.symbol << " at " << mid << " s";
        // And a video frame shows it: one frame inside the closure cue has the lips closed.
        bool seen = false;
        for (const auto& cue : cues) {
          if (cue.value != Viseme::kClosed || cue.end_s < p.start_s || cue.start_s > p.end_s) continue;
          for (auto i = static_cast<size_t>(std::ceil(cue.start_s * fps)); i < frames.size() && i / fps <= cue.end_s; ++i) {
            seen = seen || MeasureOpening(frames[i], face) < 0.05 * width;
          }
        }
        EXPECT_TRUE(seen) << c.name << " " << p.symbol << " at " << mid << " s: no frame with the lips closed";
      }
      if (p.kind == PhonemeKind::kVowel && (p.symbol == "a" || p.symbol == "e" || p.symbol == "o")) {
        ++open_vowels;
        EXPECT_GT(opening, 0.05 * width) << c.name << " " << p.symbol << " at " << mid << " s";
        // Open times inside the vowel: one run, holding the midpoint.
        const int steps = std::max(2, static_cast<int>(std::lround((p.end_s - p.start_s) * 1000)));
        int runs = 0, open_steps = 0;
        bool was_open = false;
        for (int k = 0; k <= steps; ++k) {
          const double t = p.start_s + (p.end_s - p.start_s) * k / steps;
          const bool now_open = MeasureOpening(ShapeAt(model, cues, t, so), face) >= 0.05 * width;
          if (now_open && !was_open) ++runs;
          open_steps += now_open;
          was_open = now_open;
        }
        EXPECT_EQ(runs, 1) << c.name << " " << p.symbol << " at " << mid << " s: the mouth closes inside the vowel";
        const double share = static_cast<double>(open_steps) / (steps + 1);
        EXPECT_GE(share, 0.5) << c.name << " " << p.symbol << " at " << mid << " s";
        least_open_share = std::min(least_open_share, share);
      }
    }
    EXPECT_EQ(labials, 10);  // パ べ ま み ま め も ま っぽ む, counted by hand
    EXPECT_GT(open_vowels, 15);
    std::printf("%s: %d labials closed, %d open vowels never closing (open over >= %.0f %% of each)\n", c.name,
                labials, open_vowels, 100 * least_open_share);
  }
}

}  // namespace
}  // namespace expcap::speech
