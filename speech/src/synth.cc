#include "expcap/speech/synth.h"

#include <espeak-ng/speak_lib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>

#include "expcap/base/error.h"

namespace expcap::speech {
namespace {

// espeak-ng's Japanese voice at its default 175 words per minute says about this many morae per
// second, pauses excluded (measured: 8.34 over the three sentences of tests/speech/synth_test.cc;
// near-proportional to the rate in wpm: Synth.SpeaksAtTheAskedMoraRate checks the conversion).
constexpr double kEspeakMoraePerSecondAt175Wpm = 8.3;

// One espeak-ng engine per process, initialised on first use in synchronous mode with phoneme
// events and released at exit (espeak_Terminate). espeak-ng keeps global state, so every use holds
// the mutex.
class Engine {
 public:
  static Engine& Get() {
    static Engine engine;
    return engine;
  }
  std::mutex& mutex() { return mutex_; }
  int sample_rate() const { return sample_rate_; }
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

 private:
  Engine() {
    // AUDIO_OUTPUT_SYNCHRONOUS: espeak_Synth returns when the text is spoken, every sample and
    // event having gone through the callback. DONT_EXIT: a missing data folder is an error code,
    // not exit().
    sample_rate_ = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, nullptr,
                                     espeakINITIALIZE_PHONEME_EVENTS | espeakINITIALIZE_DONT_EXIT);
    if (sample_rate_ <= 0) {
      throw Error("cannot initialise espeak-ng (is espeak-ng-data installed? Debian: espeak-ng-data)");
    }
    espeak_SetSynthCallback(&Engine::Callback);
  }
  ~Engine() { espeak_Terminate(); }

  static int Callback(short* wav, int count, espeak_EVENT* events) {
    auto* out = static_cast<Synthesis*>(events != nullptr ? events->user_data : nullptr);
    if (out == nullptr) return 0;
    if (wav != nullptr && count > 0) out->samples.insert(out->samples.end(), wav, wav + count);
    for (espeak_EVENT* e = events; e != nullptr && e->type != espeakEVENT_LIST_TERMINATED; ++e) {
      SynthEvent ev;
      ev.time_s = e->audio_position / 1000.0;
      switch (e->type) {
        case espeakEVENT_PHONEME:
          ev.type = SynthEvent::Type::kPhoneme;
          ev.phoneme.assign(e->id.string, ::strnlen(e->id.string, sizeof(e->id.string)));
          break;
        case espeakEVENT_WORD:
          ev.type = SynthEvent::Type::kWord;
          ev.text_position = e->text_position;
          break;
        case espeakEVENT_SENTENCE: ev.type = SynthEvent::Type::kSentence; break;
        case espeakEVENT_END:
        case espeakEVENT_MSG_TERMINATED: ev.type = SynthEvent::Type::kEnd; break;
        default: continue;
      }
      out->events.push_back(std::move(ev));
    }
    return 0;  // 0: continue synthesis
  }

  std::mutex mutex_;
  int sample_rate_ = 0;
};

enum class Class { kVowel, kConsonant, kNasal, kPause };

Class ClassOf(const std::string& name) {
  if (name.empty() || name[0] == '_') return Class::kPause;
  if (name[0] == 'N' || name.find('~') != std::string::npos) return Class::kNasal;
  if (std::string_view("aiueo@MIU").find(name[0]) != std::string_view::npos) return Class::kVowel;
  return Class::kConsonant;
}

char VowelOf(const std::string& name) {
  switch (name[0]) {
    case 'M': case 'U': return 'u';
    case 'I': return 'i';
    case '@': return 'a';
    default: return name[0];
  }
}

// Cost of pairing the text's phoneme p with espeak's phoneme e.
double MatchCost(const Phoneme& p, const std::string& e) {
  const Class c = ClassOf(e);
  switch (p.kind) {
    case PhonemeKind::kVowel:
      if (c == Class::kVowel) return VowelOf(e) == p.symbol[0] ? 0.0 : 1.5;
      if (c == Class::kNasal) return 1.5;  // espeak nasalises vowels before N ("u~")
      return 3.0;
    case PhonemeKind::kConsonant:
      if (c == Class::kConsonant || c == Class::kNasal) {
        return std::tolower(static_cast<unsigned char>(e[0])) == p.symbol[0] ? 0.0 : 0.4;
      }
      return 3.0;
    case PhonemeKind::kNasal:
      if (c == Class::kNasal || e[0] == 'n' || e[0] == 'm') return 0.2;
      return c == Class::kConsonant ? 0.8 : c == Class::kVowel ? 1.4 : 2.0;
    case PhonemeKind::kSokuon:
      return c == Class::kConsonant ? 0.5 : c == Class::kPause ? 0.5 : 2.0;
    case PhonemeKind::kPause:
      return c == Class::kPause ? 0.0 : 3.0;
  }
  return 3.0;
}

}  // namespace

void SynthOptions::Check() const {
  Require(!voice.empty(), "synthesis: voice name is empty");
  Require(morae_per_second == 0 || (std::isfinite(morae_per_second) && morae_per_second >= 2 &&
                                    morae_per_second <= 20),
          "synthesis: speaking rate must be in [2, 20] morae per second (or 0: espeak's default)");
  Require(pitch >= 0 && pitch <= 100, "synthesis: pitch must be in [0, 100]");
}

Synthesis Synthesize(const std::string& utf8_text, const SynthOptions& options) {
  options.Check();
  Require(!utf8_text.empty(), "synthesis: nothing to say");
  Engine& engine = Engine::Get();
  std::lock_guard<std::mutex> lock(engine.mutex());
  if (espeak_SetVoiceByName(options.voice.c_str()) != EE_OK) {
    throw Error("espeak-ng has no voice '" + options.voice + "' (Debian: espeak-ng-data)");
  }
  const int wpm = options.morae_per_second == 0
                      ? espeakRATE_NORMAL
                      : static_cast<int>(std::lround(espeakRATE_NORMAL * options.morae_per_second /
                                                     kEspeakMoraePerSecondAt175Wpm));
  espeak_SetParameter(espeakRATE, std::clamp(wpm, espeakRATE_MINIMUM, espeakRATE_MAXIMUM), 0);
  espeak_SetParameter(espeakPITCH, options.pitch, 0);
  Synthesis out;
  out.sample_rate = engine.sample_rate();
  const espeak_ERROR rc = espeak_Synth(utf8_text.c_str(), utf8_text.size() + 1, 0, POS_CHARACTER, 0,
                                       espeakCHARS_UTF8, nullptr, &out);
  if (rc != EE_OK) throw Error("espeak-ng could not synthesise the text (error " + std::to_string(rc) + ")");
  espeak_Synchronize();
  Require(!out.samples.empty(), "espeak-ng produced no audio for the text");
  return out;
}

std::vector<Phoneme> AlignToSynthesis(const std::vector<Phoneme>& phonemes, const Synthesis& synthesis) {
  // espeak's phonemes; a run of pause phonemes ("_:", "_") is one pause, starting at the first.
  std::vector<const SynthEvent*> es;
  for (const auto& e : synthesis.events) {
    if (e.type != SynthEvent::Type::kPhoneme) continue;
    if (!es.empty() && ClassOf(e.phoneme) == Class::kPause && ClassOf(es.back()->phoneme) == Class::kPause) continue;
    es.push_back(&e);
  }
  Require(!es.empty(), "espeak-ng reported no phoneme events");
  const size_t n = phonemes.size(), m = es.size();
  // Edit-distance alignment: D[i][j] = cost of the first i text phonemes against the first j.
  constexpr double kSkipText = 1.0, kSkipEspeak = 0.7;
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<std::vector<double>> d(n + 1, std::vector<double>(m + 1, inf));
  std::vector<std::vector<char>> step(n + 1, std::vector<char>(m + 1, 0));
  d[0][0] = 0;
  for (size_t i = 0; i <= n; ++i) {
    for (size_t j = 0; j <= m; ++j) {
      if (i > 0 && j > 0) {
        const double c = d[i - 1][j - 1] + MatchCost(phonemes[i - 1], es[j - 1]->phoneme);
        if (c < d[i][j]) d[i][j] = c, step[i][j] = 'm';
      }
      if (i > 0 && d[i - 1][j] + kSkipText < d[i][j]) d[i][j] = d[i - 1][j] + kSkipText, step[i][j] = 't';
      if (j > 0 && d[i][j - 1] + kSkipEspeak < d[i][j]) d[i][j] = d[i][j - 1] + kSkipEspeak, step[i][j] = 'e';
    }
  }
  std::vector<double> start(n, std::nan(""));
  for (size_t i = n, j = m; i > 0 || j > 0;) {
    const char s = step[i][j];
    if (s == 'm') {
      start[i - 1] = es[j - 1]->time_s;
      --i, --j;
    } else if (s == 't') {
      --i;
    } else {
      --j;
    }
  }
  // The end of speech: the last event (end of sentence), else the end of the audio.
  double end = synthesis.duration_s();
  for (auto it = synthesis.events.rbegin(); it != synthesis.events.rend(); ++it) {
    if (it->type == SynthEvent::Type::kEnd && it->time_s > 0) {
      end = std::min(end, it->time_s);
      break;
    }
  }
  end = std::max(end, es.back()->time_s);
  if (std::isnan(start[0])) start[0] = es.front()->time_s;
  // Unmatched phonemes share their neighbours' span in proportion to the model's durations.
  for (size_t i = 1; i < n;) {
    if (!std::isnan(start[i])) {
      ++i;
      continue;
    }
    size_t q = i;
    while (q < n && std::isnan(start[q])) ++q;
    const double t0 = start[i - 1], t1 = q < n ? start[q] : end;
    double total = 0;
    for (size_t k = i - 1; k < q; ++k) total += phonemes[k].end_s - phonemes[k].start_s;
    double acc = phonemes[i - 1].end_s - phonemes[i - 1].start_s;
    for (size_t k = i; k < q; ++k) {
      start[k] = t0 + (total > 0 ? acc / total : 0.5) * (t1 - t0);
      acc += phonemes[k].end_s - phonemes[k].start_s;
    }
    i = q;
  }
  std::vector<Phoneme> out = phonemes;
  for (size_t i = 0; i < n; ++i) {
    out[i].start_s = i > 0 ? std::max(start[i], out[i - 1].start_s) : start[i];
  }
  for (size_t i = 0; i < n; ++i) out[i].end_s = i + 1 < n ? out[i + 1].start_s : std::max(end, out[i].start_s);
  return out;
}

}  // namespace expcap::speech
