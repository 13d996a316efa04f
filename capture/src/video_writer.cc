// Encoding follows FFmpeg's doc/examples/mux.c: one video stream, frames with pts = i in a time
// base of 1/fps, packets rescaled to the stream time base and interleaved, the encoder drained
// with a null frame on Close() and the trailer written, so every frame written is in the file.
// An optional audio stream (mux.c's second stream): 16-bit PCM resampled by libswresample to the
// encoder's format, encoded in the encoder's frame size with pts = samples sent so far in a time
// base of 1/sample_rate; the last, shorter frame is padded by FFmpeg and its packet keeps the
// true duration.
#include "expcap/capture/video_writer.h"

extern "C" {
#include <libavutil/channel_layout.h>
#include <libavutil/mathematics.h>
#include <libavutil/opt.h>
#include <libavutil/pixdesc.h>
#include <libavutil/samplefmt.h>
}

#include <algorithm>
#include <cmath>
#include <exception>
#include <system_error>
#include <vector>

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
  audio.Check();
}

void AudioTrackOptions::Check() const {
  Require(sample_rate >= 0 && sample_rate <= 384000,
          "audio track: sample rate must be in [0, 384000] Hz, got " + std::to_string(sample_rate));
  Require(channels == 1 || channels == 2, "audio track: channels must be 1 or 2");
  Require(!codec.empty(), "audio track: codec name is empty");
  Require(bit_rate > 0 && bit_rate <= 1'000'000, "audio track: bit rate must be in (0, 1e6] bit/s");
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
  void WriteAudio(std::span<const int16_t> samples);
  void Close();

  std::string codec_used;
  int64_t frames_written = 0;
  int64_t audio_samples_written = 0;

 private:
  void Setup();
  void SetupAudio();
  void EncodeAndMux(const AVFrame* frame);
  void EncodeAndMuxAudio(const AVFrame* frame);
  void ConvertAudio(const int16_t* samples, int count);  // resample into audio_pending_
  void EncodePendingAudio(bool flush);
  void Abort() {
    closed_ = true;
    encoder_.reset();
    audio_encoder_.reset();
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
  // Audio (when options_.audio.sample_rate > 0).
  ffmpeg::CodecContextPtr audio_encoder_;
  ffmpeg::SwrContextPtr swr_;
  ffmpeg::FramePtr audio_frame_;
  AVStream* audio_stream_ = nullptr;  // owned by format_
  std::vector<int16_t> audio_before_setup_;    // samples given before the streams exist
  std::vector<std::vector<float>> audio_pending_;  // resampled, per channel, not yet encoded
  int64_t audio_pts_ = 0;                      // samples sent to the encoder (encoder rate)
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

  if (options_.audio.sample_rate > 0) SetupAudio();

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
  if (!audio_before_setup_.empty()) {
    std::vector<int16_t> early;
    early.swap(audio_before_setup_);
    ConvertAudio(early.data(), static_cast<int>(early.size() / static_cast<size_t>(options_.audio.channels)));
    EncodePendingAudio(false);
  }
}

void VideoWriter::Impl::SetupAudio() {
  const AudioTrackOptions& a = options_.audio;
  const AVCodec* codec = avcodec_find_encoder_by_name(a.codec.c_str());
  if (codec == nullptr) Fail("no FFmpeg audio encoder named '" + a.codec + "'");
  if (codec->type != AVMEDIA_TYPE_AUDIO) Fail("'" + a.codec + "' is not an audio encoder");
  if (avformat_query_codec(format_->oformat, codec->id, FF_COMPLIANCE_NORMAL) == 0) {
    Fail("container '" + std::string(format_->oformat->name) + "' cannot hold audio codec '" + codec->name + "'");
  }
  AVStream* stream = avformat_new_stream(format_.get(), nullptr);
  if (stream == nullptr) Fail("out of memory (audio stream)");
  audio_stream_ = stream;
  AVCodecContext* raw = avcodec_alloc_context3(codec);
  if (raw == nullptr) Fail("out of memory (audio encoder)");
  audio_encoder_.reset(raw);
  // The encoder's first sample format (AAC: planar float); the input rate when the encoder takes
  // it (AAC takes 8-96 kHz, espeak-ng's 22050 Hz among them), else the closest one it lists.
  audio_encoder_->sample_fmt = codec->sample_fmts != nullptr ? codec->sample_fmts[0] : AV_SAMPLE_FMT_FLTP;
  int rate = a.sample_rate;
  if (codec->supported_samplerates != nullptr) {
    int best = codec->supported_samplerates[0];
    for (const int* r = codec->supported_samplerates; *r != 0; ++r) {
      if (std::abs(*r - a.sample_rate) < std::abs(best - a.sample_rate)) best = *r;
    }
    rate = best;
  }
  audio_encoder_->sample_rate = rate;
  av_channel_layout_default(&audio_encoder_->ch_layout, a.channels);
  audio_encoder_->bit_rate = a.bit_rate;
  audio_encoder_->time_base = AVRational{1, rate};
  if (format_->oformat->flags & AVFMT_GLOBALHEADER) audio_encoder_->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  int rc = avcodec_open2(audio_encoder_.get(), codec, nullptr);
  if (rc < 0) Fail("cannot open audio encoder '" + a.codec + "' (" + ffmpeg::ErrorText(rc) + ")");
  rc = avcodec_parameters_from_context(audio_stream_->codecpar, audio_encoder_.get());
  if (rc < 0) Fail("cannot set audio stream parameters (" + ffmpeg::ErrorText(rc) + ")");
  audio_stream_->time_base = audio_encoder_->time_base;

  AVChannelLayout in_layout;
  av_channel_layout_default(&in_layout, a.channels);
  SwrContext* raw_swr = nullptr;
  rc = swr_alloc_set_opts2(&raw_swr, &audio_encoder_->ch_layout, audio_encoder_->sample_fmt, rate,
                           &in_layout, AV_SAMPLE_FMT_S16, a.sample_rate, 0, nullptr);
  if (rc < 0 || raw_swr == nullptr) Fail("cannot set up audio resampling (" + ffmpeg::ErrorText(rc) + ")");
  swr_.reset(raw_swr);
  rc = swr_init(swr_.get());
  if (rc < 0) Fail("cannot set up audio resampling (" + ffmpeg::ErrorText(rc) + ")");

  AVFrame* frame = av_frame_alloc();
  if (frame == nullptr) Fail("out of memory (audio frame)");
  audio_frame_.reset(frame);
  // Variable-frame-size encoders (PCM) take any count; give them 1024 at a time.
  const int frame_size = audio_encoder_->frame_size > 0 ? audio_encoder_->frame_size : 1024;
  audio_frame_->format = audio_encoder_->sample_fmt;
  audio_frame_->sample_rate = rate;
  audio_frame_->nb_samples = frame_size;
  rc = av_channel_layout_copy(&audio_frame_->ch_layout, &audio_encoder_->ch_layout);
  if (rc < 0) Fail("cannot set the audio frame's channels (" + ffmpeg::ErrorText(rc) + ")");
  rc = av_frame_get_buffer(audio_frame_.get(), 0);
  if (rc < 0) Fail("cannot allocate an audio frame (" + ffmpeg::ErrorText(rc) + ")");
  audio_pending_.assign(static_cast<size_t>(a.channels), {});
}

void VideoWriter::Impl::ConvertAudio(const int16_t* samples, int count) {
  // Output per call: what the resampler still holds plus the new samples at the new rate.
  const int out_rate = audio_encoder_->sample_rate;
  const int64_t room = av_rescale_rnd(swr_get_delay(swr_.get(), options_.audio.sample_rate) + count,
                                      out_rate, options_.audio.sample_rate, AV_ROUND_UP) + 16;
  const int channels = options_.audio.channels;
  const bool planar = av_sample_fmt_is_planar(audio_encoder_->sample_fmt) != 0;
  if (audio_encoder_->sample_fmt != AV_SAMPLE_FMT_FLTP && audio_encoder_->sample_fmt != AV_SAMPLE_FMT_FLT) {
    Fail("audio encoder '" + options_.audio.codec + "' does not take float samples");
  }
  std::vector<std::vector<float>> out(planar ? static_cast<size_t>(channels) : 1,
                                      std::vector<float>(static_cast<size_t>(room) * (planar ? 1 : static_cast<size_t>(channels))));
  std::vector<uint8_t*> out_ptrs;
  for (auto& o : out) out_ptrs.push_back(reinterpret_cast<uint8_t*>(o.data()));
  const uint8_t* in_ptr = reinterpret_cast<const uint8_t*>(samples);
  const int got = swr_convert(swr_.get(), out_ptrs.data(), static_cast<int>(room),
                              samples != nullptr ? &in_ptr : nullptr, count);
  if (got < 0) Fail("audio resampling failed (" + ffmpeg::ErrorText(got) + ")");
  for (int c = 0; c < channels; ++c) {
    auto& pending = audio_pending_[static_cast<size_t>(c)];
    for (int k = 0; k < got; ++k) {
      pending.push_back(planar ? out[static_cast<size_t>(c)][static_cast<size_t>(k)]
                               : out[0][static_cast<size_t>(k * channels + c)]);
    }
  }
}

void VideoWriter::Impl::EncodePendingAudio(bool flush) {
  const int frame_size = audio_frame_->nb_samples;
  const bool planar = av_sample_fmt_is_planar(audio_encoder_->sample_fmt) != 0;
  const int channels = options_.audio.channels;
  size_t used = 0;
  const size_t available = audio_pending_[0].size();
  while (available - used >= static_cast<size_t>(frame_size) || (flush && available > used)) {
    const int n = static_cast<int>(std::min<size_t>(frame_size, available - used));
    int rc = av_frame_make_writable(audio_frame_.get());
    if (rc < 0) Fail("cannot get a writable audio frame (" + ffmpeg::ErrorText(rc) + ")");
    audio_frame_->nb_samples = n;
    for (int c = 0; c < channels; ++c) {
      const float* src = audio_pending_[static_cast<size_t>(c)].data() + used;
      if (planar) {
        std::copy(src, src + n, reinterpret_cast<float*>(audio_frame_->data[c]));
      } else {
        auto* dst = reinterpret_cast<float*>(audio_frame_->data[0]);
        for (int k = 0; k < n; ++k) dst[k * channels + c] = src[k];
      }
    }
    audio_frame_->pts = audio_pts_;  // time base 1/sample_rate
    audio_pts_ += n;
    EncodeAndMuxAudio(audio_frame_.get());
    audio_frame_->nb_samples = frame_size;
    used += static_cast<size_t>(n);
  }
  for (auto& p : audio_pending_) p.erase(p.begin(), p.begin() + static_cast<std::ptrdiff_t>(used));
}

void VideoWriter::Impl::EncodeAndMuxAudio(const AVFrame* frame) {
  int rc = avcodec_send_frame(audio_encoder_.get(), frame);
  if (rc < 0) Fail("audio encoder refused a frame (" + ffmpeg::ErrorText(rc) + ")");
  while (true) {
    rc = avcodec_receive_packet(audio_encoder_.get(), packet_.get());
    if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return;
    if (rc < 0) Fail("audio encoding failed (" + ffmpeg::ErrorText(rc) + ")");
    ffmpeg::PacketUnrefGuard unref(packet_.get());
    av_packet_rescale_ts(packet_.get(), audio_encoder_->time_base, audio_stream_->time_base);
    packet_->stream_index = audio_stream_->index;
    rc = av_interleaved_write_frame(format_.get(), packet_.get());
    if (rc < 0) Fail("writing an audio packet failed (" + ffmpeg::ErrorText(rc) + ")");
  }
}

void VideoWriter::Impl::WriteAudio(std::span<const int16_t> samples) {
  if (closed_) throw Error("cannot write video " + path_.string() + ": already closed");
  if (options_.audio.sample_rate <= 0) Fail("the video has no audio stream (audio.sample_rate is 0)");
  if (samples.size() % static_cast<size_t>(options_.audio.channels) != 0) {
    Fail("audio samples do not divide into " + std::to_string(options_.audio.channels) + " channels");
  }
  audio_samples_written += static_cast<int64_t>(samples.size()) / options_.audio.channels;
  if (!format_) {  // the streams are set up at the first video frame
    audio_before_setup_.insert(audio_before_setup_.end(), samples.begin(), samples.end());
    return;
  }
  ConvertAudio(samples.data(), static_cast<int>(samples.size() / static_cast<size_t>(options_.audio.channels)));
  EncodePendingAudio(false);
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
  if (audio_encoder_) {
    ConvertAudio(nullptr, 0);  // what the resampler still holds
    EncodePendingAudio(true);
    EncodeAndMuxAudio(nullptr);  // drain
  }
  int rc = av_write_trailer(format_.get());
  if (rc < 0) Fail("cannot write the trailer (" + ffmpeg::ErrorText(rc) + ")");
  encoder_.reset();
  audio_encoder_.reset();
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
void VideoWriter::WriteAudio(std::span<const int16_t> samples) { impl_->WriteAudio(samples); }
void VideoWriter::Close() { impl_->Close(); }
int64_t VideoWriter::audio_samples_written() const { return impl_->audio_samples_written; }
const std::string& VideoWriter::codec_used() const { return impl_->codec_used; }
int64_t VideoWriter::frames_written() const { return impl_->frames_written; }

}  // namespace expcap::capture
