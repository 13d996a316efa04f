// Speech synthesis with espeak-ng's Japanese voice (libespeak-ng, synchronous retrieval mode: the
// samples and the phoneme events come back through a callback with their positions in the audio),
// and the alignment of the text's phonemes to those events, so that the mouth follows the sound
// (paper 5.2; the paper timed phonemes beforehand, here the synthesiser's own timing is used when
// there is audio).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "expcap/speech/timing.h"

namespace expcap::speech {

struct SynthOptions {
  std::string voice = "ja";
  // Speaking rate in morae per second; converted to espeak-ng's words per minute by its measured
  // rate for Japanese (kEspeakMoraePerSecondAt175Wpm in synth.cc). 0: espeak-ng's default.
  double morae_per_second = 7.5;
  int pitch = 50;  // espeak-ng's 0..100
  void Check() const;
};

struct SynthEvent {
  enum class Type { kWord, kSentence, kPhoneme, kEnd };
  Type type = Type::kPhoneme;
  double time_s = 0;      // position in the audio (espeak's audio_position, ms resolution)
  std::string phoneme;    // kPhoneme: espeak-ng's phoneme mnemonic ("k", "a", "t_s\\", "_:")
  int text_position = 0;  // kWord: 1-based character position in the text
};

struct Synthesis {
  int sample_rate = 0;              // Hz (22050 for espeak-ng's voices)
  std::vector<int16_t> samples;     // mono, 16-bit
  std::vector<SynthEvent> events;   // in audio order
  double duration_s() const { return sample_rate > 0 ? static_cast<double>(samples.size()) / sample_rate : 0.0; }
};

// Synthesises Japanese text (kana; speech::MoraeToKana of a Reading). Throws Error when espeak-ng
// or its Japanese voice is missing. Serialised: espeak-ng is one global engine per process.
Synthesis Synthesize(const std::string& utf8_text, const SynthOptions& options = {});

// The phonemes of the text (times from the mora model, used only for their order and kind) with
// their times replaced by the synthesiser's: the two phoneme sequences are aligned by dynamic
// programming (vowel to the same vowel, consonant to consonant, pauses to espeak's pauses); a
// phoneme espeak did not say gets its time by sharing out its neighbours' span in proportion to
// the model's durations. The result covers [first espeak phoneme, end of the audio].
std::vector<Phoneme> AlignToSynthesis(const std::vector<Phoneme>& phonemes, const Synthesis& synthesis);

}  // namespace expcap::speech
