// Encoding follows FFmpeg's doc/examples/mux.c: one video stream, frames with pts = i in a time
// base of 1/fps, packets rescaled to the stream time base and interleaved, the encoder drained
// with a null frame on Close() and the trailer written, so every frame written is in the file.
#include "expcap/capture/video_writer.h"

extern "C" {
#include <libavutil/opt.h>
#include <libavutil/pixdesc.h>
}

#include <algorithm>
#include <cmath>
#include <exception>
#include <system_error>

#include <opencv2/core.hpp>

#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "ffmpeg_raii.h"

namespace expcap::capture {

void VideoWriterOptions::Check() const {
  Require(std::isfinite(fps) && fps > 0 && fps <= 1000,
          "video writer: fps must be in (0, 1000], got " + std::to_string(fps));
  Require(!codec.empty(), "video writer: codec name is empty");
  Require(crf >= 0 && crf <= 51,
          "video writer: crf must be in [0, 51], got " + std::to_string(crf));
  Require(bit_rate >= 0, "video writer: bit_rate must be >= 0");
  Require(threads >= 0, "video writer: threads must be >= 0");
}

namespace {

// yuv420p first: what players expect from H.264/MPEG-4. MJPEG wants the full-range variant
// (its limited-range formats are "non-standard" to FFmpeg). Else whatever the encoder lists first.
AVPixelFormat ChoosePixelFormat(const AVCodec* codec) {
  if (codec->pix_fmts == nullptr) return AV_PIX_FMT_YUV420P;
  const bool full_range_first = codec->id == AV_CODEC_ID_MJPEG;
  const AVPixelFormat first = full_range_first ? AV_PIX_FMT_YUVJ420P : AV_PIX_FMT_YUV420P;
  const AVPixelFormat second = full_range_first ? AV_PIX_FMT_YUV420P : AV_PIX_FMT_YUVJ420P;
  for (AVPixelFormat wanted : {first, second}) {
    for (const AVPixelFormat* p = codec->pix_fmts; *p != AV_PIX_FMT_NONE; ++p) {
      if (*p == wanted) return wanted;
    }
  }
  return codec->pix_fmts[0];
}

}  // namespace

class VideoWriter::Impl {
 public:
  Impl(const std::filesystem::path& path, int width, int height, const VideoWriterOptions& options)
      : path_(path),
        temp_(TemporarySiblingPath(path)),
        width_(width),
        height_(height),
        options_(options),
        uncaught_at_open_(std::uncaught_exceptions()) {
    options_.Check();
    Require(width >= 0 && height >= 0,
            "cannot write video " + path.string() + ": negative frame size");
    ffmpeg::QuietLogging();
    if (width_ > 0 && height_ > 0) Setup();
  }

  ~Impl() {
    if (closed_) return;
    // Unwinding from an exception: the video is incomplete, keep any earlier file untouched.
    if (std::uncaught_exceptions() > uncaught_at_open_) {
      Abort();
      return;
    }
    try {
      Close();
    } catch (...) {
      Abort();
    }
  }

  void Write(const cv::Mat& bgr);
  void Close();

  std::string codec_used;
  int64_t frames_written = 0;

 private:
  void Setup();
  void EncodeAndMux(const AVFrame* frame);
  void Abort() {
    closed_ = true;
    encoder_.reset();
    format_.reset();  // closes the temporary file
    std::error_code ec;
    std::filesystem::remove(temp_, ec);
  }
  [[noreturn]] void Fail(const std::string& what) {
    Abort();
    throw Error("cannot write video " + path_.string() + ": " + what);
  }

  std::filesystem::path path_, temp_;
  int width_, height_;                      // size of the frames given to Write()
  int coded_width_ = 0, coded_height_ = 0;  // size encoded (padded to even for 4:2:0)
  VideoWriterOptions options_;
  int uncaught_at_open_;
  bool closed_ = false;
  ffmpeg::OutputFormatContextPtr format_;
  ffmpeg::CodecContextPtr encoder_;
  ffmpeg::FramePtr frame_;
  ffmpeg::PacketPtr packet_;
  ffmpeg::SwsContextPtr sws_;
  AVStream* stream_ = nullptr;  // owned by format_
};

void VideoWriter::Impl::Setup() {
  AVFormatContext* raw_format = nullptr;
  // The container is guessed from the final name (.mp4, .mkv, ...); bytes go to the temporary file.
  int rc = avformat_alloc_output_context2(&raw_format, nullptr, nullptr, path_.c_str());
  if (rc < 0 || raw_format == nullptr) {
    Fail("no container format for extension '" + path_.extension().string() +
         "' (use .mp4, .mkv, .avi, .mov, .gif)");
  }
  format_.reset(raw_format);

  // A .gif holds only GIF frames: the default codec (H.264) becomes FFmpeg's gif encoder there,
  // which ChoosePixelFormat feeds with its first format, rgb8 (a fixed 3-3-2 palette, dithered by
  // swscale): enough for line drawings, not for photographs.
  const bool gif = std::string(format_->oformat->name) == "gif";
  const std::string codec_name = gif && options_.codec == "libx264" ? "gif" : options_.codec;
  const AVCodec* codec = avcodec_find_encoder_by_name(codec_name.c_str());
  if (codec == nullptr && options_.codec == "libx264") {
    codec = avcodec_find_encoder_by_name("mpeg4");  // FFmpeg built without libx264
  }
  if (codec == nullptr) Fail("no FFmpeg encoder named '" + options_.codec + "'");
  if (codec->type != AVMEDIA_TYPE_VIDEO) Fail("'" + options_.codec + "' is not a video encoder");
  if (avformat_query_codec(format_->oformat, codec->id, FF_COMPLIANCE_NORMAL) == 0) {
    Fail("container '" + std::string(format_->oformat->name) + "' cannot hold codec '" +
         codec->name + "'");
  }
  codec_used = codec->name;

  const AVPixelFormat pix_fmt = ChoosePixelFormat(codec);
  const AVPixFmtDescriptor* desc = av_pix_fmt_desc_get(pix_fmt);
  // Chroma-subsampled formats (yuv420p: 2x2) need sizes that are multiples of the subsampling.
  // Odd sizes are padded by repeating the last column/row, so no pixel of the input is lost and
  // the padding is invisible at the border; a reader sees (width+1) and/or (height+1).
  const int step_x = 1 << desc->log2_chroma_w, step_y = 1 << desc->log2_chroma_h;
  coded_width_ = (width_ + step_x - 1) / step_x * step_x;
  coded_height_ = (height_ + step_y - 1) / step_y * step_y;

  AVStream* stream = avformat_new_stream(format_.get(), nullptr);
  if (stream == nullptr) Fail("out of memory (stream)");
  stream_ = stream;
  AVCodecContext* raw_encoder = avcodec_alloc_context3(codec);
  if (raw_encoder == nullptr) Fail("out of memory (encoder)");
  encoder_.reset(raw_encoder);

  const AVRational frame_rate = av_d2q(options_.fps, 65535);
  encoder_->width = coded_width_;
  encoder_->height = coded_height_;
  encoder_->pix_fmt = pix_fmt;
  encoder_->framerate = frame_rate;
  encoder_->time_base = av_inv_q(frame_rate);
  encoder_->sample_aspect_ratio = AVRational{1, 1};
  encoder_->thread_count = options_.threads;
  // A key frame every 2 s keeps seeking cheap.
  encoder_->gop_size = std::max(1, static_cast<int>(std::lround(2 * options_.fps)));
  if (format_->oformat->flags & AVFMT_GLOBALHEADER) encoder_->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;

  AVDictionary* raw_dict = nullptr;
  const std::string name = codec->name;
  if (name == "libx264" || name == "libx265") {
    av_dict_set(&raw_dict, "crf", std::to_string(options_.crf).c_str(), 0);
    av_dict_set(&raw_dict, "preset", options_.preset.c_str(), 0);
    if (options_.bit_rate > 0) encoder_->bit_rate = options_.bit_rate;
  } else if (options_.bit_rate > 0) {
    encoder_->bit_rate = options_.bit_rate;
  } else if (name == "mpeg4" || name == "mjpeg" || name == "mpeg2video" || name == "mpeg1video") {
    // Constant quantiser from crf: qscale = crf / 6 (crf 18 -> 3, near transparent).
    encoder_->flags |= AV_CODEC_FLAG_QSCALE;
    encoder_->global_quality =
        FF_QP2LAMBDA * std::clamp(static_cast<int>(std::lround(options_.crf / 6.0)), 1, 31);
  }
  std::unique_ptr<AVDictionary, ffmpeg::DictionaryDeleter> dict_guard;
  rc = avcodec_open2(encoder_.get(), codec, &raw_dict);
  dict_guard.reset(raw_dict);  // options the encoder did not consume
  if (rc < 0) {
    Fail("cannot open encoder '" + name + "' at " + std::to_string(coded_width_) + "x" +
         std::to_string(coded_height_) + " (" + ffmpeg::ErrorText(rc) + ")");
  }
  rc = avcodec_parameters_from_context(stream_->codecpar, encoder_.get());
  if (rc < 0) Fail("cannot set stream parameters (" + ffmpeg::ErrorText(rc) + ")");
  stream_->time_base = encoder_->time_base;
  stream_->avg_frame_rate = frame_rate;
  stream_->r_frame_rate = frame_rate;

  if ((format_->oformat->flags & AVFMT_NOFILE) == 0) {
    AVIOContext* pb = nullptr;
    rc = avio_open(&pb, temp_.c_str(), AVIO_FLAG_WRITE);
    if (rc < 0) Fail("cannot create " + temp_.string() + " (" + ffmpeg::ErrorText(rc) + ")");
    format_->pb = pb;  // closed by OutputFormatContextDeleter
  }
  rc = avformat_write_header(format_.get(), nullptr);
  if (rc < 0) Fail("cannot write the container header (" + ffmpeg::ErrorText(rc) + ")");

  AVFrame* raw_frame = av_frame_alloc();
  if (raw_frame == nullptr) Fail("out of memory (frame)");
  frame_.reset(raw_frame);
  frame_->format = pix_fmt;
  frame_->width = coded_width_;
  frame_->height = coded_height_;
  rc = av_frame_get_buffer(frame_.get(), 0);
  if (rc < 0) Fail("cannot allocate a frame (" + ffmpeg::ErrorText(rc) + ")");
  AVPacket* raw_packet = av_packet_alloc();
  if (raw_packet == nullptr) Fail("out of memory (packet)");
  packet_.reset(raw_packet);
  SwsContext* raw_sws =
      sws_getContext(coded_width_, coded_height_, AV_PIX_FMT_BGR24, coded_width_, coded_height_,
                     pix_fmt, SWS_BILINEAR | SWS_ACCURATE_RND, nullptr, nullptr, nullptr);
  if (raw_sws == nullptr) Fail("cannot convert BGR to " + std::string(desc->name));
  sws_.reset(raw_sws);
}

void VideoWriter::Impl::EncodeAndMux(const AVFrame* frame) {
  int rc = avcodec_send_frame(encoder_.get(), frame);
  if (rc < 0) Fail("encoder refused a frame (" + ffmpeg::ErrorText(rc) + ")");
  while (true) {
    rc = avcodec_receive_packet(encoder_.get(), packet_.get());
    if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return;
    if (rc < 0) Fail("encoding failed (" + ffmpeg::ErrorText(rc) + ")");
    ffmpeg::PacketUnrefGuard unref(packet_.get());
    av_packet_rescale_ts(packet_.get(), encoder_->time_base, stream_->time_base);
    packet_->stream_index = stream_->index;
    rc = av_interleaved_write_frame(format_.get(), packet_.get());
    if (rc < 0) Fail("writing a packet failed (" + ffmpeg::ErrorText(rc) + ")");
  }
}

void VideoWriter::Impl::Write(const cv::Mat& bgr) {
  if (closed_) throw Error("cannot write video " + path_.string() + ": already closed");
  if (bgr.empty()) Fail("frame " + std::to_string(frames_written) + " is empty");
  if (bgr.type() != CV_8UC3) {
    Fail("frame " + std::to_string(frames_written) + " is not 8-bit BGR (OpenCV type " +
         std::to_string(bgr.type()) + ")");
  }
  if (!format_) {
    width_ = bgr.cols;
    height_ = bgr.rows;
    Setup();
  }
  if (bgr.cols != width_ || bgr.rows != height_) {
    Fail("frame " + std::to_string(frames_written) + " is " + std::to_string(bgr.cols) + "x" +
         std::to_string(bgr.rows) + ", the video is " + std::to_string(width_) + "x" +
         std::to_string(height_));
  }
  cv::Mat padded = bgr;
  if (coded_width_ != width_ || coded_height_ != height_) {
    cv::copyMakeBorder(bgr, padded, 0, coded_height_ - height_, 0, coded_width_ - width_,
                       cv::BORDER_REPLICATE);
  } else if (!bgr.isContinuous()) {
    padded = bgr.clone();
  }
  // The encoder may still hold a reference to the previous frame's buffers.
  int rc = av_frame_make_writable(frame_.get());
  if (rc < 0) Fail("cannot get a writable frame (" + ffmpeg::ErrorText(rc) + ")");
  const uint8_t* src[1] = {padded.data};
  const int src_stride[1] = {static_cast<int>(padded.step[0])};
  sws_scale(sws_.get(), src, src_stride, 0, coded_height_, frame_->data, frame_->linesize);
  frame_->pts = frames_written;  // time base 1/fps: frame i is shown at i / fps seconds
  EncodeAndMux(frame_.get());
  ++frames_written;
}

void VideoWriter::Impl::Close() {
  if (closed_) return;
  if (!format_) Fail("no frame was written, so the frame size is unknown");
  EncodeAndMux(nullptr);  // drain: B-frames and lookahead still buffered in the encoder
  int rc = av_write_trailer(format_.get());
  if (rc < 0) Fail("cannot write the trailer (" + ffmpeg::ErrorText(rc) + ")");
  encoder_.reset();
  format_.reset();  // flushes and closes the temporary file
  closed_ = true;
  std::error_code ec;
  std::filesystem::rename(temp_, path_, ec);
  if (ec) {
    std::filesystem::remove(temp_, ec);
    throw Error("cannot write video " + path_.string() + ": rename failed (" + ec.message() + ")");
  }
}

std::unique_ptr<VideoWriter> VideoWriter::Open(const std::filesystem::path& path, int width,
                                               int height, const VideoWriterOptions& options) {
  return std::unique_ptr<VideoWriter>(
      new VideoWriter(std::make_unique<Impl>(path, width, height, options)));
}

VideoWriter::VideoWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
VideoWriter::~VideoWriter() = default;  // Impl's destructor closes (or discards when unwinding)
void VideoWriter::Write(const cv::Mat& bgr) { impl_->Write(bgr); }
void VideoWriter::Close() { impl_->Close(); }
const std::string& VideoWriter::codec_used() const { return impl_->codec_used; }
int64_t VideoWriter::frames_written() const { return impl_->frames_written; }

}  // namespace expcap::capture
