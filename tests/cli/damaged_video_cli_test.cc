// The damaged-video corpus (issue 12): made at test time from the project's own synthetic clip
// (`expcap synth`) in four containers (H.264/MP4 as synth writes it, MPEG-4/AVI and FFV1/MKV
// re-encoded by capture's writer, raw YUV4MPEG written here), each damaged in the ways real files
// break: cut at many offsets, bits flipped, blocks zeroed, chunks shuffled, and a header claiming
// a huge frame size. The commands that read video (probe on every file; track and batch, which
// also track, on a share) must end with a result (exit 0; `probe --count` counts the corrupt
// packets) or a one-line error (exit 1, the "expcap: error: ..." line only), never a signal, a
// hang (kTimeoutS), an internal error (exit 3), a sanitizer report, or a peak resident memory above
// kMaxRssMb. caricature-video (which tracks, then renders) and animate's --hair VIDEO (one frame
// of the video) join them on a share.
#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "expcap/capture/video_reader.h"
#include "expcap/capture/video_writer.h"
#include "expcap/landmarks/formats.h"
#include "test_support.h"

namespace expcap {
namespace {

using testing::TempDir;

// A command that takes longer than this on an 80-frame-second clip is hung.
constexpr double kTimeoutS = 60.0;
// Peak resident memory of one command. The largest legitimate use is the track command with
// dlib's model (about 170 MB, README "Memory"); a reader that believed a damaged header's frame size
// would need gigabytes. Under AddressSanitizer the shadow memory and the quarantine of freed
// blocks (256 MB by default) come on top.
#if defined(__SANITIZE_ADDRESS__)
constexpr long kMaxRssMb = 1024;
#else
constexpr long kMaxRssMb = 512;
#endif
constexpr int kFrames = 20;
constexpr int kWidth = 128, kHeight = 96;

std::string Bin() {
  const auto from_env = testing::ExpcapBinary();
  return from_env.empty() ? std::string(EXPCAP_TEST_BINARY) : from_env.string();
}

std::string ReadBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteBytes(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
}

struct ProgramRun {
  bool timed_out = false;
  int signal = 0;       // terminating signal, 0 if it exited
  int exit_code = -1;
  long max_rss_mb = 0;  // peak resident set of the process (getrusage of the child)
  double seconds = 0;
  std::string out, err;
};

// Runs `args` (argv[0] = the program) without a shell, so that the resource usage is the
// program's own; kills it after kTimeoutS.
ProgramRun RunProgram(const std::vector<std::string>& args, const std::filesystem::path& scratch) {
  const auto out_path = scratch / "stdout", err_path = scratch / "stderr";
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    const int in = open("/dev/null", O_RDONLY);
    const int out = open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in < 0 || out < 0 || err < 0) _exit(127);
    dup2(in, 0);
    dup2(out, 1);
    dup2(err, 2);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  ProgramRun r;
  if (pid < 0) {
    ADD_FAILURE() << "fork failed";
    return r;
  }
  int status = 0;
  rusage usage{};
  for (;;) {
    const pid_t done = wait4(pid, &status, WNOHANG, &usage);
    if (done == pid) break;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!r.timed_out && elapsed > kTimeoutS) {
      r.timed_out = true;
      kill(pid, SIGKILL);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  r.max_rss_mb = usage.ru_maxrss / 1024;  // kilobytes on Linux
  r.out = ReadBytes(out_path);
  r.err = ReadBytes(err_path);
  return r;
}

// The contract for one run; returns true for a result (exit 0), false for a one-line error.
bool ExpectResultOrOneLineError(const ProgramRun& r, const std::string& what) {
  EXPECT_FALSE(r.timed_out) << what << ": hung (killed after " << kTimeoutS << " s)";
  EXPECT_EQ(r.signal, 0) << what << ": killed by signal " << r.signal << "\n" << r.err;
  EXPECT_LE(r.max_rss_mb, kMaxRssMb) << what << ": peak memory " << r.max_rss_mb << " MB";
  EXPECT_THAT(r.err, ::testing::Not(::testing::HasSubstr("ERROR: AddressSanitizer"))) << what;
  EXPECT_THAT(r.err, ::testing::Not(::testing::HasSubstr("ERROR: LeakSanitizer"))) << what;
  EXPECT_THAT(r.err, ::testing::Not(::testing::HasSubstr(": runtime error: "))) << what;
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << what << ": exit " << r.exit_code << "\n"
                                                     << r.err;
  if (r.exit_code == 1) {
    EXPECT_THAT(r.err, ::testing::StartsWith("expcap: error: ")) << what;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << what << ": " << r.err;
  }
  return r.exit_code == 0;
}

// --- the base clips --------------------------------------------------------------------------

// Raw 4:2:0 YUV4MPEG2 (the y4m demuxer believes its text header's frame size).
void WriteY4m(const std::vector<cv::Mat>& frames, const std::filesystem::path& path) {
  std::ofstream out(path, std::ios::binary);
  out << "YUV4MPEG2 W" << frames[0].cols << " H" << frames[0].rows << " F25:1 Ip A1:1 C420jpeg\n";
  for (const auto& bgr : frames) {
    cv::Mat yuv;
    cv::cvtColor(bgr, yuv, cv::COLOR_BGR2YUV_I420);
    out << "FRAME\n";
    out.write(reinterpret_cast<const char*>(yuv.data), static_cast<std::streamsize>(yuv.total()));
  }
}

struct Clip {
  std::string name;  // file name, its extension picks the container
  std::string bytes;
};

// The first occurrence of `pattern` at or after `from`, npos if none.
size_t Find(const std::string& bytes, const std::string& pattern, size_t from = 0) {
  return bytes.find(pattern, from);
}

void PutBigEndian(std::string* bytes, size_t at, uint32_t value, int width_bytes) {
  for (int i = 0; i < width_bytes; ++i)
    (*bytes)[at + i] = static_cast<char>((value >> (8 * (width_bytes - 1 - i))) & 0xff);
}
void PutLittleEndian(std::string* bytes, size_t at, uint32_t value) {
  for (int i = 0; i < 4; ++i) (*bytes)[at + i] = static_cast<char>((value >> (8 * i)) & 0xff);
}

// The container's own statement of the frame size (MP4, AVI, YUV4MPEG) replaced by `side` x `side`
// pixels, or "" if the field was not found. Where the codec carries the size itself (H.264 SPS,
// MPEG-4 VOL) the decoder may overrule it; FFV1 and raw video believe the container.
std::string ClaimFrameSize(const Clip& clip, uint32_t side) {
  std::string b = clip.bytes;
  const std::string ext = std::filesystem::path(clip.name).extension().string();
  if (ext == ".y4m") {
    const size_t end = b.find('\n');
    std::string header = b.substr(0, end);
    header.replace(header.find(" W"), header.find(' ', header.find(" W") + 1) - header.find(" W"),
                   " W" + std::to_string(side));
    header.replace(header.find(" H"), header.find(' ', header.find(" H") + 1) - header.find(" H"),
                   " H" + std::to_string(side));
    return header + b.substr(end);
  }
  if (ext == ".mp4") {
    // Visual sample entry: 'avc1', 6 reserved + 2 data-reference + 16 pre-defined bytes, then
    // width and height (16 bit); and the track header's 16.16 fixed-point width and height.
    const size_t avc1 = Find(b, "avc1");
    const size_t tkhd = Find(b, "tkhd");
    if (avc1 == std::string::npos || tkhd == std::string::npos) return "";
    PutBigEndian(&b, avc1 + 4 + 24, side, 2);
    PutBigEndian(&b, avc1 + 4 + 26, side, 2);
    const size_t tkhd_size = 4 + 4 + 8 + 8 + 4 + 4 + 8 + 4 + 36;  // version 0 up to the matrix
    PutBigEndian(&b, tkhd + tkhd_size, side << 16, 4);
    PutBigEndian(&b, tkhd + tkhd_size + 4, side << 16, 4);
    return b;
  }
  if (ext == ".avi") {
    // Main header (avih): width and height at 32 and 36 bytes into its data; the stream format
    // (strf, BITMAPINFOHEADER): biWidth and biHeight after biSize.
    const size_t avih = Find(b, "avih"), strf = Find(b, "strf");
    if (avih == std::string::npos || strf == std::string::npos) return "";
    PutLittleEndian(&b, avih + 8 + 32, side);
    PutLittleEndian(&b, avih + 8 + 36, side);
    PutLittleEndian(&b, strf + 8 + 4, side);
    PutLittleEndian(&b, strf + 8 + 8, side);
    return b;
  }
  return "";
}

// Every damaged variant of `clip` (deterministic).
std::vector<Clip> Damage(const Clip& clip) {
  std::vector<Clip> out;
  const std::string& b = clip.bytes;
  const size_t n = b.size();
  const auto stem = std::filesystem::path(clip.name).stem().string();
  const auto ext = std::filesystem::path(clip.name).extension().string();
  auto add = [&](const std::string& kind, std::string bytes) {
    out.push_back({stem + "_" + kind + ext, std::move(bytes)});
  };
  std::mt19937 rng(static_cast<uint32_t>(n));
  // Cut: in the header, through the index or the first frame, and at fractions of the file.
  std::vector<size_t> cuts = {1, 64, 1024};
  for (double f : {0.1, 0.25, 0.5, 0.75, 0.9}) cuts.push_back(static_cast<size_t>(f * n));
  cuts.push_back(n - 1);
  for (size_t c : cuts) {
    if (c > 0 && c < n) add("cut" + std::to_string(c), b.substr(0, c));
  }
  // Bit flips anywhere, and only past the first kilobyte (header intact, payload damaged).
  for (int flips : {1, 16, 256}) {
    for (size_t from : {size_t{0}, std::min<size_t>(1024, n / 4)}) {
      std::string d = b;
      std::uniform_int_distribution<size_t> at(from, n - 1);
      for (int i = 0; i < flips; ++i) d[at(rng)] ^= static_cast<char>(1 << (rng() % 8));
      add("flip" + std::to_string(flips) + "from" + std::to_string(from), std::move(d));
    }
  }
  // Zeroed blocks.
  for (auto [where, length] : {std::pair{0.02, 64.0}, {0.5, 4096.0}, {0.3, n / 8.0}}) {
    std::string d = b;
    const size_t at = static_cast<size_t>(where * n);
    const size_t len = std::min(n - at, static_cast<size_t>(length));
    std::fill(d.begin() + static_cast<std::ptrdiff_t>(at),
              d.begin() + static_cast<std::ptrdiff_t>(at + len), '\0');
    add("zero" + std::to_string(at) + "x" + std::to_string(len), std::move(d));
  }
  // Shuffled chunks (the first one kept, so that the container is still recognised, once).
  for (int chunks : {8, 32}) {
    const size_t size = (n + chunks - 1) / chunks;
    std::vector<std::string> parts;
    for (size_t at = 0; at < n; at += size) parts.push_back(b.substr(at, size));
    const bool keep_first = chunks == 32;
    std::shuffle(parts.begin() + (keep_first ? 1 : 0), parts.end(), rng);
    std::string d;
    for (const auto& p : parts) d += p;
    add("shuffle" + std::to_string(chunks), std::move(d));
  }
  // A header claiming a huge frame size: beyond what any reader should allocate for, and one
  // that is large but possible. (Matroska writes 128 and 96 in one byte each, so there is no room
  // for a larger value in place; the FFV1/AVI clip is the case of a codec that believes its
  // container.)
  if (ext != ".mkv") {
    for (uint32_t side : {12000u, 4000u}) {
      std::string d = ClaimFrameSize(clip, side);
      EXPECT_FALSE(d.empty()) << clip.name << ": frame size field not found";
      if (!d.empty()) add("size" + std::to_string(side), std::move(d));
    }
  }
  return out;
}

// The synthetic clip (once a process) and, on request, the same frames in another container.
struct Corpus {
  TempDir dir;
  std::filesystem::path truth;  // the clip's exact points, the --init of track
  std::vector<cv::Mat> frames;
  std::filesystem::path mp4;

  Corpus() {
    const auto synth = dir.path() / "synth";
    const ProgramRun r = RunProgram(
        {Bin(), "-q", "synth", "-o", synth.string(), "--people", "1", "--expressions", "happiness",
         "--frames", std::to_string(kFrames), "--width", std::to_string(kWidth), "--height",
         std::to_string(kHeight), "--iod", "28", "--seed", "3"},
        dir.path());
    if (r.exit_code != 0) throw std::runtime_error("expcap synth failed: " + r.err);
    mp4 = synth / "p00_happiness.mp4";
    truth = synth / "p00_happiness.truth.csv";
    auto reader = capture::VideoReader::Open(mp4);
    capture::Frame f;
    while (reader->Read(&f)) frames.push_back(f.bgr.clone());
  }

  // name: h264.mp4 (as synth wrote it), raw.y4m, or <encoder>.<container>.
  Clip Make(const std::string& name) {
    if (name == "h264.mp4") return {name, ReadBytes(mp4)};
    const auto path = dir.path() / name;
    if (name == "raw.y4m") {
      WriteY4m(frames, path);
    } else {
      capture::VideoWriterOptions options;
      options.codec = std::filesystem::path(name).stem().string();
      auto writer = capture::VideoWriter::Open(path, kWidth, kHeight, options);
      for (const auto& frame : frames) writer->Write(frame);
      writer->Close();
    }
    return {name, ReadBytes(path)};
  }
};

Corpus& TheCorpus() {
  static Corpus corpus;
  return corpus;
}

// One container a test case (so that ctest runs them in parallel).
class DamagedVideo : public ::testing::TestWithParam<std::string> {};

TEST_P(DamagedVideo, ProbeCountsOrRefusesEveryDamagedFile) {
  Corpus& corpus = TheCorpus();
  ASSERT_EQ(corpus.frames.size(), static_cast<size_t>(kFrames));
  const Clip clip = corpus.Make(GetParam());
  TempDir scratch;
  // The undamaged clip decodes completely and cleanly: the baseline the damage is judged by.
  WriteBytes(scratch / clip.name, clip.bytes);
  const ProgramRun base = RunProgram(
      {Bin(), "-q", "probe", "--json", "--count", (scratch / clip.name).string()}, scratch.path());
  ASSERT_EQ(base.exit_code, 0) << clip.name << ": " << base.err;
  const auto j = nlohmann::json::parse(base.out);
  EXPECT_EQ(j.at("decoded_frames").get<int>(), kFrames) << clip.name;
  EXPECT_EQ(j.at("corrupt_packets").get<int>(), 0) << clip.name;

  int results = 0, errors = 0, with_corrupt_packets = 0;
  long max_rss = 0;
  double max_s = 0;
  for (const Clip& bad : Damage(clip)) {
    const auto path = scratch / bad.name;
    WriteBytes(path, bad.bytes);
    const ProgramRun r =
        RunProgram({Bin(), "-q", "probe", "--json", "--count", path.string()}, scratch.path());
    max_rss = std::max(max_rss, r.max_rss_mb);
    max_s = std::max(max_s, r.seconds);
    if (ExpectResultOrOneLineError(r, "probe " + bad.name)) {
      ++results;
      const auto p = nlohmann::json::parse(r.out);
      // Damage never adds frames.
      EXPECT_LE(p.at("decoded_frames").get<int>(), kFrames) << bad.name;
      if (p.at("corrupt_packets").get<int>() > 0) ++with_corrupt_packets;
    } else {
      ++errors;
    }
    std::filesystem::remove(path);
  }
  std::printf("probe %s: %d results (%d with corrupt packets counted), %d one-line errors; peak "
              "memory %ld MB, slowest %.2f s\n",
              clip.name.c_str(), results, with_corrupt_packets, errors, max_rss, max_s);
  // Both outcomes occur: the corpus is neither all harmless nor all fatal.
  EXPECT_GT(results, 0);
  EXPECT_GT(errors, 0);
}

// track reads the whole video and writes the track as it goes; a failure must leave no output.
// Every fourth damaged file (all kinds of damage occur in that share), since each run also tracks.
TEST_P(DamagedVideo, TrackFinishesOrRefusesAndLeavesNoPartialOutput) {
  Corpus& corpus = TheCorpus();
  const Clip clip = corpus.Make(GetParam());
  TempDir scratch;
  int results = 0, errors = 0, runs = 0;
  long max_rss = 0;
  const std::vector<Clip> damaged = Damage(clip);
  for (size_t k = 0; k < damaged.size(); k += 4) {
    const Clip& bad = damaged[k];
    const auto path = scratch / bad.name;
    const auto track = scratch / "track.json";
    WriteBytes(path, bad.bytes);
    const ProgramRun r = RunProgram({Bin(), "-q", "track", path.string(), "--init",
                                     corpus.truth.string(), "-o", track.string()},
                                    scratch.path());
    ++runs;
    max_rss = std::max(max_rss, r.max_rss_mb);
    if (ExpectResultOrOneLineError(r, "track " + bad.name)) {
      ++results;
      const auto seq = landmarks::ReadSequenceJson(track);
      EXPECT_LE(seq.frames.size(), static_cast<size_t>(kFrames)) << bad.name;
    } else {
      ++errors;
      EXPECT_FALSE(std::filesystem::exists(track)) << bad.name << ": partial output left";
    }
    std::filesystem::remove(track);
    std::filesystem::remove(path);
  }
  std::printf("track %s: %d runs, %d results, %d one-line errors; peak memory %ld MB\n",
              clip.name.c_str(), runs, results, errors, max_rss);
  EXPECT_GT(runs, 0);
}

// caricature-video tracks the video, then renders the caricature beside it: a result (the video
// and the CSV) or a one-line error with neither left behind. Every fourth file, offset by one from
// track's share.
TEST_P(DamagedVideo, CaricatureVideoFinishesOrRefusesAndLeavesNoPartialOutput) {
  Corpus& corpus = TheCorpus();
  const Clip clip = corpus.Make(GetParam());
  TempDir scratch;
  int results = 0, errors = 0, runs = 0;
  const std::vector<Clip> damaged = Damage(clip);
  for (size_t k = 1; k < damaged.size(); k += 4) {
    const Clip& bad = damaged[k];
    // A header claiming 4000x4000 is a large but possible video: caricature-video then tracks,
    // draws and encodes 20 frames of 16 megapixels side by side (13 s here, several times that
    // under ASan on a loaded machine): real work, not a hang, which probe and track already cover.
    if (bad.name.find("size4000") != std::string::npos) continue;
    const auto path = scratch / bad.name;
    const auto out = scratch / "car.mp4", csv = scratch / "car.csv";
    WriteBytes(path, bad.bytes);
    const ProgramRun r = RunProgram({Bin(), "-q", "caricature-video", path.string(), "--init",
                                     corpus.truth.string(), "-o", out.string(), "--csv",
                                     csv.string()},
                                    scratch.path());
    ++runs;
    EXPECT_LE(r.max_rss_mb, kMaxRssMb) << bad.name;
    if (r.seconds > 5) std::printf("caricature-video %s: %.1f s\n", bad.name.c_str(), r.seconds);
    if (ExpectResultOrOneLineError(r, "caricature-video " + bad.name)) {
      ++results;
      EXPECT_TRUE(std::filesystem::exists(out)) << bad.name;
      EXPECT_LE(landmarks::ReadTrackCsv(csv).frames.size(), static_cast<size_t>(kFrames))
          << bad.name;
    } else {
      ++errors;
      EXPECT_FALSE(std::filesystem::exists(out)) << bad.name << ": partial video left";
      EXPECT_FALSE(std::filesystem::exists(csv)) << bad.name << ": partial CSV left";
    }
    for (const auto& f : {out, csv, path}) std::filesystem::remove(f);
  }
  std::printf("caricature-video %s: %d runs, %d results, %d one-line errors\n", clip.name.c_str(),
              runs, results, errors);
  EXPECT_GT(runs, 0);
}

// animate --hair VIDEO reads one frame of the video for the hair: a damaged video gives an
// animation or a one-line error, nothing half-written. Every eighth file.
TEST_P(DamagedVideo, AnimateHairFromADamagedVideoFinishesOrRefuses) {
  Corpus& corpus = TheCorpus();
  const Clip clip = corpus.Make(GetParam());
  TempDir scratch;
  int results = 0, errors = 0;
  const auto motion = scratch / "motion.json";
  const ProgramRun n = RunProgram(
      {Bin(), "-q", "normalize", corpus.truth.string(), "-o", motion.string()}, scratch.path());
  ASSERT_EQ(n.exit_code, 0) << n.err;
  const std::vector<Clip> damaged = Damage(clip);
  for (size_t k = 3; k < damaged.size(); k += 8) {
    const Clip& bad = damaged[k];
    const auto path = scratch / bad.name;
    const auto out = scratch / "anim.gif";
    WriteBytes(path, bad.bytes);
    const ProgramRun r = RunProgram({Bin(), "-q", "animate", corpus.truth.string(), "--motion",
                                     motion.string(), "--hair", path.string(), "--size", "128",
                                     "-o", out.string()},
                                    scratch.path());
    EXPECT_LE(r.max_rss_mb, kMaxRssMb) << bad.name;
    if (ExpectResultOrOneLineError(r, "animate --hair " + bad.name)) {
      ++results;
      EXPECT_TRUE(std::filesystem::exists(out)) << bad.name;
    } else {
      ++errors;
      EXPECT_FALSE(std::filesystem::exists(out)) << bad.name << ": partial output left";
    }
    std::filesystem::remove(out);
    std::filesystem::remove(path);
  }
  std::printf("animate --hair %s: %d results, %d one-line errors\n", clip.name.c_str(), results,
              errors);
  EXPECT_GT(results + errors, 0);
}

// batch runs track (and the steps after it) as child processes, one item a damaged file: the
// batch itself ends normally (exit 0 all done, 1 some failed), and every failed item is recorded
// with a one-line error that is not a child killed by a signal.
TEST_P(DamagedVideo, BatchRecordsEveryDamagedFileAsDoneOrFailed) {
  Corpus& corpus = TheCorpus();
  const Clip clip = corpus.Make(GetParam());
  TempDir scratch;
  const std::vector<Clip> damaged = Damage(clip);
  std::ofstream manifest(scratch / "manifest.csv");
  manifest << "video,person,expression,init\n";
  int items = 0;
  for (size_t k = 2; k < damaged.size(); k += 4) {
    WriteBytes(scratch / damaged[k].name, damaged[k].bytes);
    manifest << (scratch / damaged[k].name).string() << ",p" << k << ",happiness,"
             << corpus.truth.string() << "\n";
    ++items;
  }
  manifest.close();
  const ProgramRun r = RunProgram({Bin(), "-q", "batch", (scratch / "manifest.csv").string(),
                                   "--db", (scratch / "lib.sqlite").string(), "-o",
                                   (scratch / "out").string(), "--jobs", "1"},
                                  scratch.path());
  EXPECT_FALSE(r.timed_out) << "batch hung";
  EXPECT_EQ(r.signal, 0) << r.err;
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << "exit " << r.exit_code << "\n" << r.err;
  EXPECT_LE(r.max_rss_mb, kMaxRssMb);
  EXPECT_THAT(r.err, ::testing::Not(::testing::HasSubstr("ERROR: AddressSanitizer")));
  const auto summary = nlohmann::json::parse(ReadBytes(scratch / "out" / "summary.json"));
  ASSERT_EQ(summary.at("items").size(), static_cast<size_t>(items));
  int failed = 0;
  for (const auto& item : summary.at("items")) {
    const std::string status = item.at("status").get<std::string>();
    EXPECT_TRUE(status == "done" || status == "failed") << item.dump();
    if (status == "failed") {
      ++failed;
      const std::string error = item.at("error").get<std::string>();
      EXPECT_FALSE(error.empty()) << item.dump();
      EXPECT_EQ(error.find('\n'), std::string::npos) << error;
      EXPECT_THAT(error, ::testing::Not(::testing::HasSubstr("signal"))) << error;
    }
  }
  EXPECT_EQ(r.exit_code == 1, failed > 0) << r.out;
  std::printf("batch %s: %d items, %d failed\n", clip.name.c_str(), items, failed);
}

INSTANTIATE_TEST_SUITE_P(Containers, DamagedVideo,
                         ::testing::Values("h264.mp4", "mpeg4.avi", "ffv1.mkv", "ffv1.avi",
                                           "raw.y4m"),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           std::string name = info.param;
                           std::replace(name.begin(), name.end(), '.', '_');
                           return name;
                         });

}  // namespace
}  // namespace expcap
