// Build step: writes the compiled form of dlib's 68-point shape predictor (tracking/shape_cascade.h,
// ShapeCascade::Compiled: the arrays a fit reads, ~66 MB) next to the face detector, so that
// `expcap track` reads it into place instead of parsing dlib's 100 MB file (0.25 s CPU on every
// run). The file records the model's size and modification time;
// ShapeCascade::Load uses it only for that model.
//   expcap_write_cascade MODEL.dat OUT.cascade [LEVELS TREES]
// LEVELS and TREES keep only the first levels and trees of each (small fuzz seeds).
#include <cstdio>
#include <exception>
#include <fstream>
#include <iterator>
#include <string>

#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/tracking/shape_cascade.h"

int main(int argc, char** argv) {
  if (argc != 3 && argc != 5) {
    std::fprintf(stderr, "usage: %s MODEL.dat OUT.cascade [LEVELS TREES]\n", argv[0]);
    return 2;
  }
  try {
    std::ifstream in(argv[1], std::ios::binary);
    expcap::Require(in.good(), std::string("cannot open '") + argv[1] + "'");
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    using expcap::tracking::ShapeCascade;
    ShapeCascade cascade = ShapeCascade::Parse(bytes, argv[1]);
    if (argc == 5) cascade = cascade.Truncated(std::stoi(argv[3]), std::stoi(argv[4]));
    expcap::WriteFileAtomically(argv[2], cascade.Compiled(ShapeCascade::StampOf(argv[1])));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "expcap_write_cascade: %s\n", e.what());
    return 1;
  }
  return 0;
}
