// The sequence of mouth shapes for an utterance (paper 5.2 (3)): contiguous cues (which basic shape
// when), and the 59-point face at any time, blending the basic shapes between cues.
#pragma once

#include <string>
#include <vector>

#include "expcap/landmarks/shape.h"
#include "expcap/speech/mouth.h"
#include "expcap/speech/timing.h"

namespace expcap::speech {

struct MouthCue {
  double start_s = 0, end_s = 0;  // seconds; cue k ends where cue k+1 starts
  Viseme value = Viseme::kRest;
};

struct SequenceOptions {
  // Blend between two cues over this time, centred on their boundary (never more than a quarter of
  // either cue, so that every cue shows its own shape for at least half its length): no popping.
  double transition_s = 0.08;
  // Lips stay closed at least this long for p, b, m and N before them (5.2 (3)(a)); a shorter
  // closure grows into its neighbours (at most a quarter of each). 0.1 s keeps the closed plateau
  // (half the cue) longer than a frame at 25 fps and above.
  double min_closure_s = 0.1;
  // N not before a labial: lips closed for this share of it, then the following shape (5.2 (3)(c)).
  double nasal_closed_fraction = 0.5;
  // Q: the shape before is held for this share of it, then the following shape (5.2 (3)(b)).
  double sokuon_hold_fraction = 0.6;
  // Rest after the last phoneme, seconds.
  double tail_s = 0.3;
  void Check() const;
};

// Cues from phonemes with times (from the mora model or aligned to the audio), covering
// [0, last phoneme's end + tail_s]; rest before the first phoneme and during pauses. Rules:
// a vowel shows its own shape; a consonant the following vowel's, except p, b, m (and N before
// them), which close the lips; N elsewhere closes the lips for a while, then shows what follows;
// Q holds the previous shape for a while, then shows what follows. Neighbouring equal cues merge.
std::vector<MouthCue> MouthCues(const std::vector<Phoneme>& phonemes, const SequenceOptions& options = {});

// The face at time t_s: cue shapes held, blended with a smooth step across each boundary.
landmarks::Shape ShapeAt(const MouthModel& model, const std::vector<MouthCue>& cues, double t_s,
                         const SequenceOptions& options = {});

// Frames at `fps` (frame i at i / fps) from 0 to the last cue's end.
std::vector<landmarks::Shape> Animate(const MouthModel& model, const std::vector<MouthCue>& cues,
                                      double fps, const SequenceOptions& options = {});

}  // namespace expcap::speech
