// Writing a synthetic clip to disk: the video through capture::VideoWriter and its ground truth
// through landmarks/formats.h. Kept apart from the renderer so that code which only renders in
// memory does not link the encoder.
#include <filesystem>
#include <system_error>

#include "expcap/base/error.h"
#include "expcap/capture/video_writer.h"
#include "expcap/landmarks/formats.h"
#include "expcap/samples/synthetic.h"

namespace expcap::samples {

WrittenClip WriteClip(const Person& person, const ClipOptions& options,
                      const std::filesystem::path& dir, const std::string& name,
                      ProgressFn progress) {
  options.Check();
  Require(!name.empty() && name.find('/') == std::string::npos,
          "synthetic clip: invalid clip name '" + name + "'");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  Require(!ec && std::filesystem::is_directory(dir),
          "synthetic clip: cannot create output folder '" + dir.string() + "': " + ec.message());
  WrittenClip out;
  out.video = dir / (name + ".mp4");
  out.truth_csv = dir / (name + ".truth.csv");
  out.truth_json = dir / (name + ".truth.json");

  const ClipGenerator gen(person, options);
  capture::VideoWriterOptions wo;
  wo.fps = options.fps;
  wo.crf = options.crf;
  auto writer = capture::VideoWriter::Open(out.video, options.width, options.height, wo);
  const int n = gen.num_frames();
  ReportProgress(progress, 0, n);
  for (int k = 0; k < n; ++k) {
    writer->Write(gen.RenderFrame(k));
    ReportProgress(progress, k + 1, n);
  }
  writer->Close();
  out.frames = static_cast<int>(writer->frames_written());

  const landmarks::ShapeSequence truth = gen.TruthSequence(out.video.filename().string());
  landmarks::WriteTrackCsv(truth, out.truth_csv);
  landmarks::WriteSequenceJson(truth, out.truth_json);
  return out;
}

}  // namespace expcap::samples
