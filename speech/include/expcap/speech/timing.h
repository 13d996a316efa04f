// Phonemes with times (paper 5.2 (2)): the mora-timing model used without audio, and the place
// where the synthesiser's own phoneme times replace it (speech/synth.h, AlignToEvents).
#pragma once

#include <string>
#include <vector>

#include "expcap/speech/text.h"

namespace expcap::speech {

enum class PhonemeKind { kConsonant, kVowel, kNasal, kSokuon, kPause };

struct Phoneme {
  PhonemeKind kind = PhonemeKind::kVowel;
  // "k", "sh", "ky" (consonant), "a".."o" (vowel), "N", "Q", "_" (phrase break), "__" (sentence end)
  std::string symbol;
  int mora = 0;      // index of the mora it starts in (Reading::morae)
  bool long_vowel = false;  // a vowel lengthened by ー (it spans two morae)
  double start_s = 0, end_s = 0;  // seconds from the start of the utterance
};

struct MoraTimingOptions {
  // Speaking rate in morae per second. 7.5 is within the usual range of read Japanese (about 7 to 8
  // morae/s for read speech and news; conversation is faster, careful speech slower).
  double morae_per_second = 7.5;
  // Share of a CV mora taken by its consonant (Japanese CV morae are close to isochronous; the
  // vowel is the longer part).
  double consonant_fraction = 0.35;
  double phrase_pause_s = 0.25;    // 、 ,
  double sentence_pause_s = 0.5;   // 。 . ! ?
  double lead_in_s = 0.2;          // silence (the mouth at rest) before the first phoneme
  void Check() const;
};

// Phonemes of the morae in order, with times from the mora-timing model (the first starting at
// lead_in_s): every mora lasts
// 1 / morae_per_second (N, Q and ー too), pauses last their own time. A ー lengthens the vowel
// before it (one phoneme spanning both morae).
std::vector<Phoneme> TimeMorae(const std::vector<Mora>& morae, const MoraTimingOptions& options = {});

}  // namespace expcap::speech
