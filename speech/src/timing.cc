#include "expcap/speech/timing.h"

#include <cmath>

#include "expcap/base/error.h"

namespace expcap::speech {

void MoraTimingOptions::Check() const {
  Require(std::isfinite(morae_per_second) && morae_per_second >= 1 && morae_per_second <= 30,
          "speaking rate must be in [1, 30] morae per second, got " + std::to_string(morae_per_second));
  Require(consonant_fraction > 0 && consonant_fraction < 1,
          "consonant fraction must be in (0, 1), got " + std::to_string(consonant_fraction));
  Require(std::isfinite(phrase_pause_s) && phrase_pause_s >= 0 && phrase_pause_s <= 10,
          "phrase pause must be in [0, 10] s");
  Require(std::isfinite(sentence_pause_s) && sentence_pause_s >= 0 && sentence_pause_s <= 10,
          "sentence pause must be in [0, 10] s");
  Require(std::isfinite(lead_in_s) && lead_in_s >= 0 && lead_in_s <= 10, "lead-in must be in [0, 10] s");
}

std::vector<Phoneme> TimeMorae(const std::vector<Mora>& morae, const MoraTimingOptions& options) {
  options.Check();
  const double mora_s = 1.0 / options.morae_per_second;
  std::vector<Phoneme> out;
  double t = options.lead_in_s;
  auto push = [&](PhonemeKind kind, std::string symbol, int mora, double duration) {
    Phoneme p;
    p.kind = kind;
    p.symbol = std::move(symbol);
    p.mora = mora;
    p.start_s = t;
    p.end_s = t + duration;
    t = p.end_s;
    out.push_back(std::move(p));
  };
  for (size_t k = 0; k < morae.size(); ++k) {
    const Mora& m = morae[k];
    const int index = static_cast<int>(k);
    switch (m.kind) {
      case MoraKind::kSyllable:
        if (!m.consonant.empty()) {
          push(PhonemeKind::kConsonant, m.consonant, index, options.consonant_fraction * mora_s);
          push(PhonemeKind::kVowel, std::string(1, m.vowel), index,
               (1 - options.consonant_fraction) * mora_s);
        } else {
          push(PhonemeKind::kVowel, std::string(1, m.vowel), index, mora_s);
        }
        break;
      case MoraKind::kNasal: push(PhonemeKind::kNasal, "N", index, mora_s); break;
      case MoraKind::kSokuon: push(PhonemeKind::kSokuon, "Q", index, mora_s); break;
      case MoraKind::kLong:
        if (!out.empty() && out.back().kind == PhonemeKind::kVowel) {
          out.back().end_s += mora_s;
          out.back().long_vowel = true;
          t = out.back().end_s;
        } else {
          push(PhonemeKind::kVowel, std::string(1, m.vowel), index, mora_s);
        }
        break;
      case MoraKind::kPause:
        push(PhonemeKind::kPause, m.sentence_end ? "__" : "_", index,
             m.sentence_end ? options.sentence_pause_s : options.phrase_pause_s);
        break;
    }
  }
  return out;
}

}  // namespace expcap::speech
