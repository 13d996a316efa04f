// Build step: writes dlib's frontal HOG face detector in dlib's plain serialisation
// (frontal_face_detector.dat, ~150 kB). dlib ships the detector only as a compressed string in its
// headers, and get_frontal_face_detector() decodes it with an order-4 entropy coder: 0.3-0.4 s CPU
// on every run that detects a face, the largest fixed cost of `expcap track --init auto` after
// the model load. Reading this file instead takes ~5 ms (tracking/src/face_detector.cc).
//   expcap_write_face_detector OUT.dat
#include <cstdio>
#include <exception>
#include <sstream>

#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/serialize.h>

#include "expcap/base/atomic_file.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT.dat\n", argv[0]);
    return 2;
  }
  try {
    std::ostringstream out;
    dlib::serialize(dlib::get_frontal_face_detector(), out);
    expcap::WriteFileAtomically(argv[1], out.str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "expcap_write_face_detector: %s\n", e.what());
    return 1;
  }
  return 0;
}
