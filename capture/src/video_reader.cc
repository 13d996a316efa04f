// Decoding follows FFmpeg's doc/examples/demux_decode.c: demux packets of the best video stream,
// send them to the decoder, receive frames until EAGAIN, and at end of input send a null packet and
// receive until AVERROR_EOF so the frames still buffered in the decoder (B-frame reordering, frame
// threads) are not lost.
#include "expcap/capture/video_reader.h"

extern "C" {
#include <libavutil/display.h>
#include <libavutil/imgutils.h>
#include <libavutil/log.h>
#include <libavutil/pixdesc.h>
}

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <optional>
#include <system_error>

#include "expcap/base/error.h"
#include "ffmpeg_raii.h"

namespace expcap::capture {
namespace ffmpeg {

void QuietLogging() {
  static std::once_flag once;
  std::call_once(once, [] { av_log_set_level(AV_LOG_QUIET); });
}

namespace {

int ReadMemory(void* opaque, uint8_t* buffer, int size) {
  auto* in = static_cast<MemoryInput*>(opaque);
  const int64_t total = static_cast<int64_t>(in->bytes.size());
  if (in->position >= total) return AVERROR_EOF;
  const int n = static_cast<int>(std::min<int64_t>(size, total - in->position));
  std::memcpy(buffer, in->bytes.data() + in->position, static_cast<size_t>(n));
  in->position += n;
  return n;
}

int64_t SeekMemory(void* opaque, int64_t offset, int whence) {
  auto* in = static_cast<MemoryInput*>(opaque);
  const int64_t total = static_cast<int64_t>(in->bytes.size());
  if ((whence & AVSEEK_SIZE) != 0) return total;
  int64_t base = 0;
  switch (whence & ~AVSEEK_FORCE) {
    case SEEK_SET: base = 0; break;
    case SEEK_CUR: base = in->position; break;
    case SEEK_END: base = total; break;
    default: return AVERROR(EINVAL);
  }
  // Overflow-safe: offsets come from the (possibly damaged) container.
  if ((offset > 0 && base > INT64_MAX - offset) || base + offset < 0) return AVERROR(EINVAL);
  in->position = base + offset;  // past the end is allowed; reads there return EOF
  return in->position;
}

}  // namespace

void AvioContextDeleter::operator()(AVIOContext* io) const {
  if (io == nullptr) return;
  av_freep(&io->buffer);  // the buffer may have been reallocated by FFmpeg: free the current one
  avio_context_free(&io);
}

AvioContextPtr MakeMemoryIo(MemoryInput* input) {
  constexpr int kBufferSize = 1 << 16;
  auto* buffer = static_cast<unsigned char*>(av_malloc(kBufferSize));
  if (buffer == nullptr) return nullptr;
  AVIOContext* io =
      avio_alloc_context(buffer, kBufferSize, 0, input, &ReadMemory, nullptr, &SeekMemory);
  if (io == nullptr) {
    av_free(buffer);
    return nullptr;
  }
  return AvioContextPtr(io);
}

}  // namespace ffmpeg

namespace {

// Consecutive decoder/demuxer errors after which a file is declared unreadable rather than
// retried forever (guards against a hang on a stream that fails at the same spot).
constexpr int kMaxConsecutiveErrors = 500;

double ToSeconds(int64_t value, AVRational time_base) { return value * av_q2d(time_base); }

}  // namespace

// How stored frames are turned to be shown upright: the operation ffmpeg 5.1's command-line tool
// inserts for the display matrix (fftools/ffmpeg_filter.c, configure_input_video_filter, with
// cmdutils.c get_rotation), so our frames equal what `ffmpeg -i clip.mp4 frame.png` writes.
enum class Orientation {
  kNone,
  kClockwise90,         // transpose=clock
  kCounterClockwise90,  // transpose=cclock
  kRotate180,           // hflip + vflip
  kHorizontalFlip,      // hflip
  kVerticalFlip,        // vflip
  kTranspose,           // transpose=cclock_flip: x and y swapped
  kAntiTranspose,       // transpose=clock_flip
};

namespace {

struct OrientationChoice {
  Orientation op = Orientation::kNone;
  int rotation_cw_deg = 0;  // clockwise degrees of the rotation part
  bool mirror = false;
};

// `matrix`: the 3x3 16.16/2.30 fixed-point display matrix (libavutil/display.h). Throws for an
// angle that is not a multiple of 90 degrees (ffmpeg would rotate and crop; we refuse instead).
OrientationChoice ChooseOrientation(const int32_t* matrix, const std::string& path) {
  const double ccw = av_display_rotation_get(matrix);
  if (!std::isfinite(ccw)) return {};  // degenerate matrix: nothing to apply
  double theta = -std::round(ccw);     // clockwise degrees to display upright
  theta -= 360 * std::floor(theta / 360 + 0.9 / 360);
  OrientationChoice c;
  if (std::fabs(theta - 90) < 1.0) {
    c.rotation_cw_deg = 90;
    c.mirror = matrix[3] > 0;
    c.op = c.mirror ? Orientation::kTranspose : Orientation::kClockwise90;
  } else if (std::fabs(theta - 180) < 1.0) {
    const bool h = matrix[0] < 0, v = matrix[4] < 0;
    c.op = h && v ? Orientation::kRotate180
           : h    ? Orientation::kHorizontalFlip
           : v    ? Orientation::kVerticalFlip
                  : Orientation::kNone;
    c.rotation_cw_deg = h && v ? 180 : (v ? 180 : 0);
    c.mirror = h != v;
  } else if (std::fabs(theta - 270) < 1.0) {
    c.rotation_cw_deg = 270;
    c.mirror = matrix[3] < 0;
    c.op = c.mirror ? Orientation::kAntiTranspose : Orientation::kCounterClockwise90;
  } else if (std::fabs(theta) > 1.0) {
    char text[200];
    std::snprintf(text, sizeof(text),
                  "cannot read video %s: its display rotation of %.1f deg is not a multiple of "
                  "90 deg; read it as stored with --no-autorotate",
                  path.c_str(), ccw);
    throw Error(text);
  } else if (matrix[4] < 0) {
    c.op = Orientation::kVerticalFlip;
    c.rotation_cw_deg = 180;
    c.mirror = true;
  }
  return c;
}

cv::Mat Orient(cv::Mat stored, Orientation op) {
  cv::Mat out;
  switch (op) {
    case Orientation::kNone: return stored;
    case Orientation::kClockwise90: cv::rotate(stored, out, cv::ROTATE_90_CLOCKWISE); break;
    case Orientation::kCounterClockwise90:
      cv::rotate(stored, out, cv::ROTATE_90_COUNTERCLOCKWISE);
      break;
    case Orientation::kRotate180: cv::rotate(stored, out, cv::ROTATE_180); break;
    case Orientation::kHorizontalFlip: cv::flip(stored, out, 1); break;
    case Orientation::kVerticalFlip: cv::flip(stored, out, 0); break;
    case Orientation::kTranspose: cv::transpose(stored, out); break;
    case Orientation::kAntiTranspose: {
      cv::Mat t;
      cv::transpose(stored, t);
      cv::flip(t, out, -1);
      break;
    }
  }
  return out;
}

}  // namespace

void VideoReaderOptions::Check() const {
  Require(threads >= 0, "video reader: threads must be >= 0, got " + std::to_string(threads));
  Require(max_frame_pixels > 0, "video reader: max_frame_pixels must be > 0, got " +
                                    std::to_string(max_frame_pixels));
}

class VideoReader::Impl {
 public:
  Impl(const std::filesystem::path& path, const VideoReaderOptions& options);
  Impl(std::string bytes, const std::string& name, const VideoReaderOptions& options);

  bool Read(Frame* frame);
  void SeekTo(double t_s);

  SourceInfo info;
  int64_t corrupt_packets = 0;

 private:
  // After format_ is open: picks the video stream, opens its decoder, fills info.
  void OpenStream(const VideoReaderOptions& options);
  // Decodes the next frame into frame_ (no conversion). False at the end of the stream.
  bool DecodeNext();
  // Timestamp of frame_ in seconds from the stream start.
  double FrameTimestamp();
  // At the end of the stream: throws if the frames stopped more than a quarter of the stated
  // duration early while the demuxer ran into the physical end of the file, and the corrupt
  // packets seen do not account for the gap. That is a cut file (containers without an index,
  // such as Matroska or AVI without idx1, open fine when cut) or one damaged beyond where the
  // demuxer resyncs. Smaller gaps are what damaged packets dropped by the demuxer look like
  // (AVI-like containers then shift later timestamps): fewer frames, not an error.
  void CheckReachedTheEnd();
  // Converts frame_ to 8-bit BGR (or grey with VideoReaderOptions::gray), turned upright when
  // autorotating.
  cv::Mat Convert();
  // Fills `out` with frame_ converted: bgr, or gray when gray_ is set.
  void ConvertInto(Frame* out) {
    (gray_ ? out->gray : out->bgr) = Convert();
    (gray_ ? out->bgr : out->gray).release();
  }
  // Throws for a frame larger than the options allow (a damaged header's claim, usually).
  void CheckFrameSize(int width, int height) const {
    if (static_cast<int64_t>(width) * height > max_frame_pixels_) {
      Fail("frame size " + std::to_string(width) + "x" + std::to_string(height) +
           " is larger than the reader's limit of " + std::to_string(max_frame_pixels_) +
           " pixels (damaged header?)");
    }
  }
  [[noreturn]] void Fail(const std::string& what) const {
    throw Error("cannot read video " + path_.string() + ": " + what);
  }

  std::filesystem::path path_;
  // OpenBuffer's bytes and their AVIOContext: declared before format_ so that they outlive it.
  std::unique_ptr<ffmpeg::MemoryInput> memory_;
  ffmpeg::InputFormatContextPtr format_;
  ffmpeg::CodecContextPtr decoder_;
  ffmpeg::PacketPtr packet_;
  ffmpeg::FramePtr frame_;
  ffmpeg::SwsContextPtr sws_;
  // Parameters sws_ was made for; rebuilt when a frame differs (size or format changes mid-stream).
  int sws_width_ = 0, sws_height_ = 0, sws_format_ = -1, sws_colorspace_ = -1, sws_range_ = -1;
  // Grey from a format whose first plane is 8-bit luma: sws_'s output is a function of each
  // pixel's luma alone (the range expansion 16-235 -> 0-255, or none), tabulated from sws_
  // itself when it is made (MakeLumaTable) and applied to the plane: the same pixels, without
  // swscale's per-line machinery (4 % of a one-thread `expcap track`, issue 7). Empty: use sws_.
  std::vector<uint8_t> luma_table_;
  void MakeLumaTable(int w, int h, int fmt);
  AVStream* stream_ = nullptr;  // owned by format_
  int stream_index_ = -1;
  int64_t max_frame_pixels_ = 0;  // VideoReaderOptions::max_frame_pixels
  bool gray_ = false;             // VideoReaderOptions::gray
  int64_t start_pts_ = 0;   // stream start time, stream time base
  bool draining_ = false;   // null packet sent: only buffered frames remain
  bool finished_ = false;   // decoder returned AVERROR_EOF
  int64_t next_index_ = 0;  // index of the next frame returned
  double last_timestamp_s_ = -1.0;
  bool duration_from_stream_ = false;  // info.duration_s is the video stream's own duration
  bool end_checked_ = false;
  std::optional<Frame> pending_;  // frame found by SeekTo, returned by the next Read
  Orientation orientation_ = Orientation::kNone;
};

VideoReader::Impl::Impl(const std::filesystem::path& path, const VideoReaderOptions& options)
    : path_(path) {
  options.Check();
  ffmpeg::QuietLogging();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) Fail("no such file");
  if (std::filesystem::is_directory(path, ec)) Fail("is a folder, not a video file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) Fail("cannot get file size: " + ec.message());
  if (size == 0) Fail("file is empty (0 bytes)");

  AVFormatContext* raw_format = nullptr;
  int rc = avformat_open_input(&raw_format, path.c_str(), nullptr, nullptr);
  // On failure avformat_open_input frees the context itself; own it only on success.
  if (rc < 0) Fail("not a video FFmpeg can open (" + ffmpeg::ErrorText(rc) + ")");
  format_.reset(raw_format);
  OpenStream(options);
}

VideoReader::Impl::Impl(std::string bytes, const std::string& name,
                        const VideoReaderOptions& options)
    : path_(name), memory_(std::make_unique<ffmpeg::MemoryInput>(std::move(bytes))) {
  options.Check();
  ffmpeg::QuietLogging();
  if (memory_->bytes.empty()) Fail("file is empty (0 bytes)");
  memory_->io = ffmpeg::MakeMemoryIo(memory_.get());
  if (!memory_->io) Fail("out of memory allocating the input buffer");
  AVFormatContext* raw_format = avformat_alloc_context();
  if (raw_format == nullptr) Fail("out of memory");
  raw_format->pb = memory_->io.get();
  raw_format->flags |= AVFMT_FLAG_CUSTOM_IO;  // avformat_close_input leaves pb to memory_
  int rc = avformat_open_input(&raw_format, nullptr, nullptr, nullptr);
  // On failure avformat_open_input frees the context (not the custom pb) itself.
  if (rc < 0) Fail("not a video FFmpeg can open (" + ffmpeg::ErrorText(rc) + ")");
  format_.reset(raw_format);
  OpenStream(options);
}

void VideoReader::Impl::OpenStream(const VideoReaderOptions& options) {
  max_frame_pixels_ = options.max_frame_pixels;
  gray_ = options.gray;
  // Before avformat_find_stream_info, whose trial decoding would already allocate frames of the
  // size the container claims.
  for (unsigned i = 0; i < format_->nb_streams; ++i) {
    const AVCodecParameters* p = format_->streams[i]->codecpar;
    if (p->codec_type == AVMEDIA_TYPE_VIDEO) CheckFrameSize(p->width, p->height);
  }
  int rc = avformat_find_stream_info(format_.get(), nullptr);
  if (rc < 0) Fail("cannot read stream information (" + ffmpeg::ErrorText(rc) + ")");

  const AVCodec* codec = nullptr;
  rc = av_find_best_stream(format_.get(), AVMEDIA_TYPE_VIDEO, -1, -1, &codec, 0);
  if (rc == AVERROR_STREAM_NOT_FOUND) Fail("contains no video stream");
  if (rc == AVERROR_DECODER_NOT_FOUND || codec == nullptr) {
    Fail("no decoder for its video codec");
  }
  if (rc < 0) Fail("no usable video stream (" + ffmpeg::ErrorText(rc) + ")");
  stream_index_ = rc;
  stream_ = format_->streams[stream_index_];
  const AVCodecParameters* par = stream_->codecpar;
  if (par->width <= 0 || par->height <= 0) Fail("video stream has no frame size");
  CheckFrameSize(par->width, par->height);

  // Truncation check for containers with an index (MP4/MOV with the index at the front, MKV
  // cues): an index entry past the end of the file means bytes are missing.
  const int entries = avformat_index_get_entries_count(stream_);
  if (entries > 0 && format_->pb != nullptr) {
    const int64_t file_bytes = avio_size(format_->pb);
    const AVIndexEntry* last = avformat_index_get_entry(stream_, entries - 1);
    if (file_bytes > 0 && last != nullptr && last->pos >= 0 &&
        last->pos + last->size > file_bytes) {
      Fail("file is truncated (its index refers to byte " + std::to_string(last->pos + last->size) +
           " but the file has " + std::to_string(file_bytes) + " bytes)");
    }
  }

  AVCodecContext* raw_decoder = avcodec_alloc_context3(codec);
  if (raw_decoder == nullptr) Fail("out of memory allocating the decoder");
  decoder_.reset(raw_decoder);
  rc = avcodec_parameters_to_context(decoder_.get(), par);
  if (rc < 0) Fail("bad codec parameters (" + ffmpeg::ErrorText(rc) + ")");
  decoder_->thread_count = options.threads;
  decoder_->thread_type = FF_THREAD_FRAME | FF_THREAD_SLICE;
  decoder_->pkt_timebase = stream_->time_base;
  // FFmpeg's own check at frame allocation, for sizes that change in the middle of the stream.
  decoder_->max_pixels = max_frame_pixels_;
  rc = avcodec_open2(decoder_.get(), codec, nullptr);
  if (rc < 0)
    Fail("cannot open the " + std::string(codec->name) + " decoder (" + ffmpeg::ErrorText(rc) +
         ")");

  AVPacket* raw_packet = av_packet_alloc();
  if (raw_packet == nullptr) Fail("out of memory");
  packet_.reset(raw_packet);
  AVFrame* raw_frame = av_frame_alloc();
  if (raw_frame == nullptr) Fail("out of memory");
  frame_.reset(raw_frame);

  start_pts_ = stream_->start_time != AV_NOPTS_VALUE ? stream_->start_time : 0;

  info.path = path_.string();
  info.width = par->width;
  info.height = par->height;
  const AVRational rate = av_guess_frame_rate(format_.get(), stream_, nullptr);
  info.fps = (rate.num > 0 && rate.den > 0) ? av_q2d(rate) : 0.0;
  if (stream_->duration != AV_NOPTS_VALUE && stream_->duration > 0) {
    info.duration_s = ToSeconds(stream_->duration, stream_->time_base);
    duration_from_stream_ = true;
  } else if (format_->duration != AV_NOPTS_VALUE && format_->duration > 0) {
    info.duration_s = static_cast<double>(format_->duration) / AV_TIME_BASE;
  }
  info.frame_count = stream_->nb_frames > 0 ? stream_->nb_frames : -1;
  info.codec = avcodec_get_name(par->codec_id);
  const char* pix_name = av_get_pix_fmt_name(static_cast<AVPixelFormat>(par->format));
  info.pixel_format = pix_name != nullptr ? pix_name : "unknown";
  size_t matrix_size = 0;
  const uint8_t* matrix = av_stream_get_side_data(stream_, AV_PKT_DATA_DISPLAYMATRIX, &matrix_size);
  if (matrix != nullptr && matrix_size >= 9 * sizeof(int32_t)) {
    const double angle = av_display_rotation_get(reinterpret_cast<const int32_t*>(matrix));
    // +0.0 turns a -0 into 0 so "rotation: -0" is never reported.
    if (std::isfinite(angle)) info.rotation_deg = angle + 0.0;
    if (options.autorotate) {
      const OrientationChoice c =
          ChooseOrientation(reinterpret_cast<const int32_t*>(matrix), path_.string());
      orientation_ = c.op;
      info.applied_rotation_deg = c.rotation_cw_deg;
      info.applied_mirror = c.mirror;
      // A quarter turn (or a transpose) swaps the delivered frame's sides.
      if (c.op == Orientation::kClockwise90 || c.op == Orientation::kCounterClockwise90 ||
          c.op == Orientation::kTranspose || c.op == Orientation::kAntiTranspose) {
        std::swap(info.width, info.height);
      }
    }
  }
  info.bit_rate = par->bit_rate > 0 ? par->bit_rate : format_->bit_rate;
}

bool VideoReader::Impl::DecodeNext() {
  int consecutive_errors = 0;
  while (!finished_) {
    int rc = avcodec_receive_frame(decoder_.get(), frame_.get());
    if (rc == 0) return true;
    if (rc == AVERROR_EOF) {
      finished_ = true;
      break;
    }
    if (rc != AVERROR(EAGAIN)) {
      // A frame that failed to decode (reported late with frame threading): skip it.
      ++corrupt_packets;
      if (++consecutive_errors > kMaxConsecutiveErrors)
        Fail("decoder fails repeatedly (" + ffmpeg::ErrorText(rc) + ")");
      continue;
    }
    if (draining_) {
      // EAGAIN after the null packet would loop forever; the decoder has nothing more.
      finished_ = true;
      break;
    }
    rc = av_read_frame(format_.get(), packet_.get());
    if (rc < 0) {
      // End of file, or a read error on a truncated/damaged file: either way drain what the
      // decoder holds. A non-EOF error counts as corrupt data.
      if (rc != AVERROR_EOF) ++corrupt_packets;
      avcodec_send_packet(decoder_.get(), nullptr);
      draining_ = true;
      continue;
    }
    ffmpeg::PacketUnrefGuard unref(packet_.get());
    if (packet_->stream_index != stream_index_) continue;
    rc = avcodec_send_packet(decoder_.get(), packet_.get());
    if (rc < 0 && rc != AVERROR(EAGAIN)) {
      ++corrupt_packets;
      if (++consecutive_errors > kMaxConsecutiveErrors)
        Fail("decoder fails repeatedly (" + ffmpeg::ErrorText(rc) + ")");
    }
  }
  return false;
}

void VideoReader::Impl::CheckReachedTheEnd() {
  if (end_checked_ || last_timestamp_s_ < 0 || info.duration_s <= 0 || info.fps <= 0) return;
  end_checked_ = true;
  const double frame_s = 1.0 / info.fps;
  const double end_s = last_timestamp_s_ + frame_s;
  // The stream's own duration is exact up to a frame; a container duration may include a longer
  // audio track.
  const double tolerance_s =
      std::max(duration_from_stream_ ? 2.5 * frame_s : 1.0, 0.25 * info.duration_s);
  const bool hit_end_of_file = format_->pb != nullptr && avio_feof(format_->pb) != 0;
  const double missing_frames = (info.duration_s - end_s) * info.fps;
  if (hit_end_of_file && end_s + tolerance_s < info.duration_s &&
      missing_frames > static_cast<double>(corrupt_packets) + 2.5) {
    char text[160];
    std::snprintf(text, sizeof(text),
                  "file is truncated or damaged: frames end at %.3f s but the container says "
                  "%.3f s (last frame index %lld)",
                  end_s, info.duration_s, static_cast<long long>(next_index_ - 1));
    Fail(text);
  }
}

double VideoReader::Impl::FrameTimestamp() {
  const int64_t pts = frame_->best_effort_timestamp;
  if (pts == AV_NOPTS_VALUE) {
    // No timestamp at all: continue from the previous one at the nominal rate.
    const double step = info.fps > 0 ? 1.0 / info.fps : 0.0;
    return last_timestamp_s_ < 0 ? 0.0 : last_timestamp_s_ + step;
  }
  return ToSeconds(pts - start_pts_, stream_->time_base);
}

cv::Mat VideoReader::Impl::Convert() {
  const int w = frame_->width, h = frame_->height, fmt = frame_->format;
  const int colorspace = frame_->colorspace, range = frame_->color_range;
  CheckFrameSize(w, h);
  if (!sws_ || w != sws_width_ || h != sws_height_ || fmt != sws_format_ ||
      colorspace != sws_colorspace_ || range != sws_range_) {
    SwsContext* raw = sws_getContext(w, h, static_cast<AVPixelFormat>(fmt), w, h,
                                     gray_ ? AV_PIX_FMT_GRAY8 : AV_PIX_FMT_BGR24,
                                     SWS_BILINEAR | SWS_ACCURATE_RND | SWS_FULL_CHR_H_INT, nullptr,
                                     nullptr, nullptr);
    if (raw == nullptr) {
      Fail("cannot convert pixel format " + info.pixel_format + (gray_ ? " to grey" : " to BGR"));
    }
    sws_.reset(raw);
    // YUV->RGB matrix from the stream's colour metadata (BT.601 when unspecified, as players do
    // for SD content); full ("JPEG") range when flagged.
    const int cs = (colorspace == AVCOL_SPC_BT709) ? SWS_CS_ITU709 : SWS_CS_DEFAULT;
    const int* coefficients = sws_getCoefficients(cs);
    int* inv_table = nullptr;
    int* table = nullptr;
    int src_range = 0, dst_range = 0, brightness = 0, contrast = 0, saturation = 0;
    if (sws_getColorspaceDetails(sws_.get(), &inv_table, &src_range, &table, &dst_range,
                                 &brightness, &contrast, &saturation) >= 0) {
      if (range == AVCOL_RANGE_JPEG) src_range = 1;
      sws_setColorspaceDetails(sws_.get(), coefficients, src_range, table, dst_range, brightness,
                               contrast, saturation);
    }
    luma_table_.clear();
    if (gray_) MakeLumaTable(w, h, fmt);
    sws_width_ = w;
    sws_height_ = h;
    sws_format_ = fmt;
    sws_colorspace_ = colorspace;
    sws_range_ = range;
  }
  cv::Mat out(h, w, gray_ ? CV_8UC1 : CV_8UC3);
  if (!luma_table_.empty()) {
    const uint8_t* table = luma_table_.data();
    for (int y = 0; y < h; ++y) {
      const uint8_t* in = frame_->data[0] + static_cast<ptrdiff_t>(y) * frame_->linesize[0];
      uint8_t* row = out.ptr<uint8_t>(y);
      for (int x = 0; x < w; ++x) row[x] = table[in[x]];
    }
    return Orient(std::move(out), orientation_);
  }
  uint8_t* dst[1] = {out.data};
  const int dst_stride[1] = {static_cast<int>(out.step[0])};
  sws_scale(sws_.get(), frame_->data, frame_->linesize, 0, h, dst, dst_stride);
  return Orient(std::move(out), orientation_);
}

void VideoReader::Impl::MakeLumaTable(int w, int h, int fmt) {
  const AVPixFmtDescriptor* desc = av_pix_fmt_desc_get(static_cast<AVPixelFormat>(fmt));
  if (desc == nullptr || static_cast<int64_t>(w) * h < 256 * 8 ||
      (desc->flags & (AV_PIX_FMT_FLAG_RGB | AV_PIX_FMT_FLAG_PAL | AV_PIX_FMT_FLAG_HWACCEL |
                      AV_PIX_FMT_FLAG_BITSTREAM | AV_PIX_FMT_FLAG_BAYER | AV_PIX_FMT_FLAG_FLOAT)) ||
      !((desc->flags & AV_PIX_FMT_FLAG_PLANAR) || desc->nb_components == 1) ||
      desc->comp[0].plane != 0 || desc->comp[0].depth != 8 || desc->comp[0].step != 1 ||
      desc->comp[0].shift != 0 || desc->comp[0].offset != 0) {
    return;
  }
  // A frame of this size and format whose luma runs through 0-255, each level at 8 or more places
  // with other chroma (and alpha) values, converted by sws_: each level's grey, and a check that
  // the grey depends on the luma alone. It does not when the stream's matrix is not swscale's
  // default (BT.709: the grey is then BT.601's luma of the RGB, chroma included): no table.
  uint8_t* planes[4] = {};
  int linesize[4] = {};
  if (av_image_alloc(planes, linesize, w, h, static_cast<AVPixelFormat>(fmt), 32) < 0) return;
  int num_planes = 0;
  for (int c = 0; c < desc->nb_components; ++c) num_planes = std::max(num_planes, desc->comp[c].plane + 1);
  for (int p = 1; p < num_planes && planes[p] != nullptr; ++p) {
    const int ph = p == 3 ? h : AV_CEIL_RSHIFT(h, desc->log2_chroma_h);
    for (int y = 0; y < ph; ++y) {
      for (int x = 0; x < linesize[p]; ++x) {
        planes[p][y * linesize[p] + x] = static_cast<uint8_t>((37 * x + 101 * y + 59 * p) & 255);
      }
    }
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) planes[0][y * linesize[0] + x] = static_cast<uint8_t>((y * w + x) & 255);
  }
  cv::Mat grey(h, w, CV_8UC1);
  uint8_t* dst[1] = {grey.data};
  const int dst_stride[1] = {static_cast<int>(grey.step[0])};
  sws_scale(sws_.get(), planes, linesize, 0, h, dst, dst_stride);
  std::vector<int> table(256, -1);
  bool pure = true;
  for (int y = 0; y < h && pure; ++y) {
    for (int x = 0; x < w; ++x) {
      const int level = planes[0][y * linesize[0] + x], out = grey.at<uint8_t>(y, x);
      if (table[static_cast<size_t>(level)] < 0) table[static_cast<size_t>(level)] = out;
      if (table[static_cast<size_t>(level)] != out) {
        pure = false;
        break;
      }
    }
  }
  av_freep(&planes[0]);
  if (pure) luma_table_.assign(table.begin(), table.end());
}

bool VideoReader::Impl::Read(Frame* frame) {
  if (frame == nullptr) throw std::logic_error("VideoReader::Read: null frame");
  if (pending_) {
    *frame = std::move(*pending_);
    pending_.reset();
    next_index_ = frame->index + 1;
    return true;
  }
  if (!DecodeNext()) {
    CheckReachedTheEnd();
    return false;
  }
  frame->timestamp_s = FrameTimestamp();
  ConvertInto(frame);
  frame->index = next_index_++;
  last_timestamp_s_ = frame->timestamp_s;
  av_frame_unref(frame_.get());
  return true;
}

void VideoReader::Impl::SeekTo(double t_s) {
  Require(std::isfinite(t_s), "cannot seek in " + path_.string() + ": time is not a number");
  if (t_s < 0) t_s = 0;
  pending_.reset();
  // Half a microsecond of slack so that asking for exactly i/fps lands on frame i despite rounding.
  constexpr double kSlackS = 5e-7;
  // Seek to the key frame at or before t, then decode forward. Some demuxers land after the
  // target; back off (1 s, 2 s, 4 s, ... earlier) until the first decoded frame is not past t.
  double back_off_s = 0.0;
  for (int attempt = 0;; ++attempt) {
    const double target_s = std::max(0.0, t_s - back_off_s);
    const int64_t target_pts =
        start_pts_ + static_cast<int64_t>(std::floor(target_s / av_q2d(stream_->time_base)));
    int rc = av_seek_frame(format_.get(), stream_index_, target_pts, AVSEEK_FLAG_BACKWARD);
    if (rc < 0) {
      // Fallback for streams without an index: restart from the first byte.
      rc = avformat_seek_file(format_.get(), stream_index_, INT64_MIN, start_pts_, start_pts_, 0);
      if (rc < 0)
        Fail("cannot seek to " + std::to_string(t_s) + " s (" + ffmpeg::ErrorText(rc) + ")");
    }
    avcodec_flush_buffers(decoder_.get());
    end_checked_ = false;
    draining_ = false;
    finished_ = false;
    last_timestamp_s_ = -1.0;
    if (!DecodeNext()) return;  // past the end: Read() returns false
    double ts = FrameTimestamp();
    if (ts > t_s + kSlackS && target_s > 0.0 && attempt < 20) {
      back_off_s = back_off_s == 0.0 ? 1.0 : back_off_s * 2;
      av_frame_unref(frame_.get());
      continue;
    }
    // Decode forward (without colour conversion) to the first frame at or after t.
    while (ts + kSlackS < t_s) {
      last_timestamp_s_ = ts;
      av_frame_unref(frame_.get());
      if (!DecodeNext()) return;
      ts = FrameTimestamp();
    }
    Frame found;
    found.timestamp_s = ts;
    ConvertInto(&found);
    found.index = info.fps > 0 ? std::llround(ts * info.fps) : 0;
    last_timestamp_s_ = ts;
    av_frame_unref(frame_.get());
    pending_ = std::move(found);
    return;
  }
}

std::unique_ptr<VideoReader> VideoReader::Open(const std::filesystem::path& path,
                                               const VideoReaderOptions& options) {
  return std::unique_ptr<VideoReader>(new VideoReader(std::make_unique<Impl>(path, options)));
}

std::unique_ptr<VideoReader> VideoReader::OpenBuffer(std::string bytes, const std::string& name,
                                                     const VideoReaderOptions& options) {
  return std::unique_ptr<VideoReader>(
      new VideoReader(std::make_unique<Impl>(std::move(bytes), name, options)));
}

VideoReader::VideoReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
VideoReader::~VideoReader() = default;
bool VideoReader::Read(Frame* frame) { return impl_->Read(frame); }
const SourceInfo& VideoReader::info() const { return impl_->info; }
void VideoReader::SeekTo(double t_s) { impl_->SeekTo(t_s); }
int64_t VideoReader::corrupt_packets() const { return impl_->corrupt_packets; }

}  // namespace expcap::capture
