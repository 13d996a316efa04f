// Uses three installed expcap libraries: base (SHA-256), capture (write and read a clip), library
// (add an entry to an expression library and read it back). Prints what it found.
#include <cstdio>
#include <filesystem>

#include <opencv2/core.hpp>

#include "expcap/base/error.h"
#include "expcap/base/sha256.h"
#include "expcap/capture/video_reader.h"
#include "expcap/capture/video_writer.h"
#include "expcap/library/library.h"

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const std::filesystem::path dir = argv[1];
  try {
    std::printf("sha256(abc)=%s\n", expcap::Sha256Hex("abc").c_str());

    const auto clip = dir / "consumer.mp4";
    {
      auto writer = expcap::capture::VideoWriter::Open(clip, 64, 48);
      for (int i = 0; i < 4; ++i) writer->Write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(40 * i, 80, 120)));
      writer->Close();
    }
    auto reader = expcap::capture::VideoReader::Open(clip);
    expcap::capture::Frame frame;
    int frames = 0;
    while (reader->Read(&frame)) ++frames;
    std::printf("video %dx%d frames=%d\n", reader->info().width, reader->info().height, frames);

    expcap::library::Entry e;
    e.expression = "happiness";
    e.person = "someone";
    for (int k = 0; k < 3; ++k) {
      e.frame_indices.push_back(k);
      e.timestamps_s.push_back(k / 25.0);
      expcap::landmarks::Shape d;
      for (int i = 0; i < expcap::landmarks::kNumPoints; ++i) d[i] = Eigen::Vector2d(0.001 * k, 0);
      e.displacement.push_back(d);
    }
    for (int i = 0; i < expcap::landmarks::kNumPoints; ++i) {
      e.neutral_in_canonical[i] = Eigen::Vector2d(i, 2 * i);
    }
    e.provenance.input = "consumer";
    e.provenance.input_kind = "track";
    expcap::library::LibraryOptions o;
    o.create_if_missing = true;
    std::filesystem::remove(dir / "consumer.sqlite");
    expcap::library::Library lib(dir / "consumer.sqlite", o);
    const int64_t id = lib.Add(e);
    std::printf("library entries=%zu frames=%d\n", lib.List().size(), lib.Get(id).num_frames());
  } catch (const expcap::Error& err) {
    std::fprintf(stderr, "consumer: %s\n", err.what());
    return 1;
  }
  return 0;
}
