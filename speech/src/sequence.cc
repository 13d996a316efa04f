#include "expcap/speech/sequence.h"

#include <algorithm>
#include <cmath>

#include "expcap/base/error.h"

namespace expcap::speech {

void SequenceOptions::Check() const {
  Require(std::isfinite(transition_s) && transition_s >= 0 && transition_s <= 1,
          "transition time must be in [0, 1] s");
  Require(std::isfinite(min_closure_s) && min_closure_s >= 0 && min_closure_s <= 1,
          "minimum lip closure must be in [0, 1] s");
  Require(nasal_closed_fraction >= 0 && nasal_closed_fraction <= 1, "nasal closed fraction must be in [0, 1]");
  Require(sokuon_hold_fraction >= 0 && sokuon_hold_fraction <= 1, "sokuon hold fraction must be in [0, 1]");
  Require(std::isfinite(tail_s) && tail_s >= 0 && tail_s <= 10, "tail must be in [0, 10] s");
}

namespace {

bool ClosesLips(const Phoneme& p) { return p.kind == PhonemeKind::kConsonant && IsLabial(p.symbol); }

// The shape a phoneme shows on its own (before the N and Q rules split it).
Viseme Target(const std::vector<Phoneme>& ph, size_t k) {
  const Phoneme& p = ph[k];
  switch (p.kind) {
    case PhonemeKind::kVowel: return VowelViseme(p.symbol[0]);
    case PhonemeKind::kPause: return Viseme::kRest;
    case PhonemeKind::kConsonant:
      if (ClosesLips(p)) return Viseme::kClosed;
      for (size_t j = k + 1; j < ph.size(); ++j) {  // the following vowel
        if (ph[j].kind == PhonemeKind::kVowel) return VowelViseme(ph[j].symbol[0]);
        if (ph[j].kind != PhonemeKind::kConsonant) break;
      }
      return Viseme::kRest;
    case PhonemeKind::kNasal:
    case PhonemeKind::kSokuon:
      break;
  }
  // N and Q: what follows (the end of the utterance: rest).
  return k + 1 < ph.size() ? Target(ph, k + 1) : Viseme::kRest;
}

// Cues under construction; `labial` marks closures of p, b, m (and N before them), which must
// show on a frame.
struct CueList {
  std::vector<MouthCue> cues;
  std::vector<bool> labial;
  void Push(double start, double end, Viseme v, bool is_labial = false) {
    if (end <= start) return;
    if (!cues.empty() && cues.back().value == v) {
      cues.back().end_s = end;
      labial.back() = labial.back() || is_labial;
      return;
    }
    cues.push_back({start, end, v});
    labial.push_back(is_labial);
  }
};

}  // namespace

std::vector<MouthCue> MouthCues(const std::vector<Phoneme>& ph, const SequenceOptions& options) {
  options.Check();
  CueList list;
  if (ph.empty()) return {};
  list.Push(0.0, ph.front().start_s, Viseme::kRest);
  for (size_t k = 0; k < ph.size(); ++k) {
    const Phoneme& p = ph[k];
    const double a = p.start_s, b = p.end_s;
    if (p.kind == PhonemeKind::kNasal) {
      const bool before_labial = k + 1 < ph.size() && ClosesLips(ph[k + 1]);
      const double closed_until = before_labial ? b : a + options.nasal_closed_fraction * (b - a);
      list.Push(a, closed_until, Viseme::kClosed, before_labial);
      list.Push(closed_until, b, Target(ph, k));
    } else if (p.kind == PhonemeKind::kSokuon) {
      const Viseme before = list.cues.empty() ? Viseme::kRest : list.cues.back().value;
      const double hold_until = a + options.sokuon_hold_fraction * (b - a);
      list.Push(a, hold_until, before);
      list.Push(hold_until, b, Target(ph, k), ClosesLips(ph[k]));
    } else {
      list.Push(a, b, Target(ph, k), ClosesLips(p));
    }
  }
  list.Push(ph.back().end_s, ph.back().end_s + options.tail_s, Viseme::kRest);
  // Labial closures shorter than min_closure_s grow into both neighbours, taking at most a quarter
  // of the neighbouring cue and of the phoneme next to the closure (so a neighbouring vowel keeps
  // its middle), so that closed lips show on a frame.
  std::vector<MouthCue>& cues = list.cues;
  auto phoneme_length_at = [&](double t, bool ending) {  // the phoneme ending (or starting) at t
    double best = 0, distance = 1e300;
    for (const Phoneme& p : ph) {
      const double d = std::abs((ending ? p.end_s : p.start_s) - t);
      if (d < distance) distance = d, best = p.end_s - p.start_s;
    }
    return best;
  };
  for (size_t k = 1; k + 1 < cues.size(); ++k) {
    if (!list.labial[k]) continue;
    const double missing = options.min_closure_s - (cues[k].end_s - cues[k].start_s);
    if (missing <= 0) continue;
    const double before = std::min({0.5 * missing, 0.25 * (cues[k - 1].end_s - cues[k - 1].start_s),
                                    0.25 * phoneme_length_at(cues[k].start_s, true)});
    const double after = std::min({0.5 * missing, 0.25 * (cues[k + 1].end_s - cues[k + 1].start_s),
                                   0.25 * phoneme_length_at(cues[k].end_s, false)});
    cues[k - 1].end_s -= before;
    cues[k].start_s -= before;
    cues[k].end_s += after;
    cues[k + 1].start_s += after;
  }
  return cues;
}

landmarks::Shape ShapeAt(const MouthModel& model, const std::vector<MouthCue>& cues, double t,
                         const SequenceOptions& options) {
  Require(!cues.empty(), "no mouth cues");
  auto it = std::upper_bound(cues.begin(), cues.end(), t,
                             [](double x, const MouthCue& c) { return x < c.start_s; });
  size_t k = it == cues.begin() ? 0 : static_cast<size_t>(it - cues.begin()) - 1;
  k = std::min(k, cues.size() - 1);
  auto half = [&](size_t boundary) {  // half the blend across the boundary before cue `boundary`
    const double la = cues[boundary - 1].end_s - cues[boundary - 1].start_s;
    const double lb = cues[boundary].end_s - cues[boundary].start_s;
    return std::min({0.5 * options.transition_s, 0.25 * la, 0.25 * lb});
  };
  auto blend = [&](size_t from, size_t to, double x) {  // smooth step, x in [0, 1]
    const double w = x * x * (3 - 2 * x);
    const landmarks::Shape a = model.Shape(cues[from].value), b = model.Shape(cues[to].value);
    return a * (1 - w) + b * w;
  };
  if (k > 0) {
    const double h = half(k);
    if (h > 0 && t < cues[k].start_s + h) return blend(k - 1, k, (t - (cues[k].start_s - h)) / (2 * h));
  }
  if (k + 1 < cues.size()) {
    const double h = half(k + 1);
    if (h > 0 && t > cues[k].end_s - h) return blend(k, k + 1, (t - (cues[k].end_s - h)) / (2 * h));
  }
  return model.Shape(cues[k].value);
}

std::vector<landmarks::Shape> Animate(const MouthModel& model, const std::vector<MouthCue>& cues,
                                      double fps, const SequenceOptions& options) {
  options.Check();
  Require(std::isfinite(fps) && fps > 0 && fps <= 240, "frame rate must be in (0, 240]");
  Require(!cues.empty(), "no mouth cues");
  const auto frames = static_cast<size_t>(std::ceil(cues.back().end_s * fps - 1e-9));
  std::vector<landmarks::Shape> out;
  out.reserve(frames);
  for (size_t i = 0; i < std::max<size_t>(frames, 1); ++i) {
    out.push_back(ShapeAt(model, cues, static_cast<double>(i) / fps, options));
  }
  return out;
}

}  // namespace expcap::speech
