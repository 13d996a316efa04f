// The shipped mouth population (5.1 (1)).
#include "expcap/speech/mouth.h"

namespace expcap::speech {

const MouthPopulation& DefaultMouthPopulation() {
  // Measured by MouthPopulationOf over the 811 annotated faces of LFPW's training set
  // (shared/data/shapes/lfpw_train_68pt, iBUG 68-point .pts mapped to the 59 points), as faces,
  // i.e. at caricature intensity 1. tests/speech/mouth_test.cc (MouthPopulation.
  // DefaultIsTheLfpwTrainingSet) recomputes it when that data is present.
  static const MouthPopulation p{0.63413, 0.08716, 0.26070, 0.08733, 811,
                                 "LFPW training set, 811 faces, intensity 1"};
  return p;
}

}  // namespace expcap::speech
