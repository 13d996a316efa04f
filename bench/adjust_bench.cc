// caricature::Adjust alone on the merges a caricature of real annotated faces produces (the slow
// part of `expcap caricature` at high intensities and of the 811-shape animation test): per
// intensity, how many merges were broken, how long Adjust took on them (mean / max ms), how many
// it left broken (before the caricature's back-off, which this bench does not run) and how far
// it moved points. Timings are wall time on this machine: compare two builds in the same run.
//
// Usage: adjust_bench FACES_DIR [--space SPACE.json] [--step N] [--intensities 1,2,3]
//                                [--dump DIR]   (the broken merges as .pts, for a profiler)
//        adjust_bench --direct DIR            (Adjust each .pts of DIR as it is: a dump, profiled)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "expcap/base/error.h"
#include "expcap/caricature/caricature.h"
#include "expcap/caricature/constraints.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/landmarks/formats.h"

namespace fs = std::filesystem;
namespace lm = expcap::landmarks;
namespace car = expcap::caricature;

int main(int argc, char** argv) {
  try {
    if (argc < 2) {
      std::fprintf(stderr,
                   "usage: adjust_bench FACES_DIR [--space SPACE.json] [--step N] "
                   "[--intensities 1,2,3] [--dump DIR]\n");
      return 2;
    }
    if (std::string(argv[1]) == "--direct" && argc == 3) {
      std::vector<fs::path> files;
      for (const auto& e : fs::directory_iterator(argv[2])) {
        if (e.path().extension() == ".pts") files.push_back(e.path());
      }
      std::sort(files.begin(), files.end());
      int left = 0;
      double total_ms = 0, max_ms = 0, max_move = 0, sum_move = 0;
      for (const auto& f : files) {
        const lm::Shape s = lm::ReadPts(f);
        const auto t0 = std::chrono::steady_clock::now();
        const car::AdjustResult r = car::Adjust(s);
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        left += !r.ok();
        total_ms += ms;
        max_ms = std::max(max_ms, ms);
        max_move = std::max(max_move, r.max_displacement_iod);
        sum_move += r.max_displacement_iod;
      }
      std::printf("%zu shapes, %d left broken, adjust ms mean %.1f max %.1f, move IOD mean %.3f max %.3f\n",
                  files.size(), left, files.empty() ? 0.0 : total_ms / static_cast<double>(files.size()), max_ms,
                  files.empty() ? 0.0 : sum_move / static_cast<double>(files.size()), max_move);
      return 0;
    }
    const fs::path faces_dir = argv[1];
    std::string space_path, dump;
    size_t step = 1;
    std::vector<double> intensities = {1, 2, 3};
    for (int a = 2; a + 1 < argc; a += 2) {
      const std::string flag = argv[a], value = argv[a + 1];
      if (flag == "--space") {
        space_path = value;
      } else if (flag == "--step") {
        step = static_cast<size_t>(std::max(1, std::stoi(value)));
      } else if (flag == "--dump") {
        dump = value;
      } else if (flag == "--intensities") {
        intensities.clear();
        std::stringstream ss(value);
        for (std::string item; std::getline(ss, item, ',');) intensities.push_back(std::stod(item));
      } else {
        throw expcap::Error("adjust_bench: unknown flag " + flag);
      }
    }
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(faces_dir)) {
      if (e.path().extension() == ".pts") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    std::vector<lm::Shape> faces;
    for (const auto& f : files) faces.push_back(lm::ReadPts(f));
    const car::Eigenspace space =
        space_path.empty() ? car::BuildEigenspace(faces) : car::LoadEigenspace(space_path);
    std::printf("intensity  faces  broken merges  left broken  adjust ms mean / max  max move IOD\n");
    for (double k : intensities) {
      car::CaricatureOptions co;
      co.shape = k;
      co.arrangement = k;
      co.adjust = false;  // the merge only: Adjust is timed below
      int broken = 0, left = 0, n = 0;
      double total_ms = 0, max_ms = 0, max_move = 0;
      for (size_t i = 0; i < faces.size(); i += step) {
        ++n;
        const car::Caricature c = car::MakeCaricature(faces[i], space, co);
        const auto t0 = std::chrono::steady_clock::now();
        const car::AdjustResult r = car::Adjust(c.merged_in_canonical);
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        if (r.before.empty()) continue;
        ++broken;
        left += !r.ok();
        total_ms += ms;
        max_ms = std::max(max_ms, ms);
        max_move = std::max(max_move, r.max_displacement_iod);
        if (!dump.empty()) {
          fs::create_directories(dump);
          char name[64];
          std::snprintf(name, sizeof name, "%gx_%04zu.pts", k, i);
          lm::WritePts(c.merged_in_canonical, fs::path(dump) / name);
        }
      }
      std::printf("%9g  %5d  %13d  %11d  %9.1f / %7.1f  %.3f\n", k, n, broken, left,
                  broken ? total_ms / broken : 0.0, max_ms, max_move);
      std::fflush(stdout);
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "adjust_bench: %s\n", e.what());
    return 1;
  }
}
