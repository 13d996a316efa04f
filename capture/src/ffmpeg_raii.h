// Private to capture/: RAII ownership of FFmpeg objects, one deleter per type. Every wrapper takes
// ownership only after the C call that made the object succeeded, so a failed call never leaves a
// half-owned pointer behind. Input and output format contexts are released differently
// (avformat_close_input vs. avio_closep + avformat_free_context), hence two deleters.
#pragma once

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/error.h>
#include <libavutil/frame.h>
#include <libswresample/swresample.h>
#include <libswscale/swscale.h>
}

#include <cstdint>
#include <memory>
#include <string>

namespace expcap::capture::ffmpeg {

struct InputFormatContextDeleter {
  void operator()(AVFormatContext* ctx) const { avformat_close_input(&ctx); }
};
using InputFormatContextPtr = std::unique_ptr<AVFormatContext, InputFormatContextDeleter>;

// Closes the output file (when the muxer uses one) and frees the context. The trailer is not
// written here: a writer destroyed without Close() leaves an incomplete temporary file, which the
// owner removes.
struct OutputFormatContextDeleter {
  void operator()(AVFormatContext* ctx) const {
    if (ctx == nullptr) return;
    if (ctx->oformat != nullptr && (ctx->oformat->flags & AVFMT_NOFILE) == 0 &&
        ctx->pb != nullptr) {
      avio_closep(&ctx->pb);
    }
    avformat_free_context(ctx);
  }
};
using OutputFormatContextPtr = std::unique_ptr<AVFormatContext, OutputFormatContextDeleter>;

struct CodecContextDeleter {
  void operator()(AVCodecContext* ctx) const { avcodec_free_context(&ctx); }
};
using CodecContextPtr = std::unique_ptr<AVCodecContext, CodecContextDeleter>;

struct FrameDeleter {
  void operator()(AVFrame* frame) const { av_frame_free(&frame); }
};
using FramePtr = std::unique_ptr<AVFrame, FrameDeleter>;

struct PacketDeleter {
  void operator()(AVPacket* packet) const { av_packet_free(&packet); }
};
using PacketPtr = std::unique_ptr<AVPacket, PacketDeleter>;

struct SwsContextDeleter {
  void operator()(SwsContext* ctx) const { sws_freeContext(ctx); }
};
using SwsContextPtr = std::unique_ptr<SwsContext, SwsContextDeleter>;

struct SwrContextDeleter {
  void operator()(SwrContext* ctx) const { swr_free(&ctx); }
};
using SwrContextPtr = std::unique_ptr<SwrContext, SwrContextDeleter>;
// A custom AVIOContext and the buffer it currently holds (which FFmpeg may have replaced).
struct AvioContextDeleter {
  void operator()(AVIOContext* io) const;
};
using AvioContextPtr = std::unique_ptr<AVIOContext, AvioContextDeleter>;

// A whole container in memory, read through `io` (VideoReader::OpenBuffer). Seekable, size known.
struct MemoryInput {
  explicit MemoryInput(std::string data) : bytes(std::move(data)) {}
  std::string bytes;
  int64_t position = 0;
  AvioContextPtr io;  // opaque = this
};
// nullptr when out of memory.
AvioContextPtr MakeMemoryIo(MemoryInput* input);

struct DictionaryDeleter {
  void operator()(AVDictionary* dict) const { av_dict_free(&dict); }
};

// Unreferences a packet's payload when leaving scope, on every path (the packet itself is reused).
class PacketUnrefGuard {
 public:
  explicit PacketUnrefGuard(AVPacket* packet) : packet_(packet) {}
  ~PacketUnrefGuard() { av_packet_unref(packet_); }
  PacketUnrefGuard(const PacketUnrefGuard&) = delete;
  PacketUnrefGuard& operator=(const PacketUnrefGuard&) = delete;

 private:
  AVPacket* packet_;
};

// FFmpeg's text for an AVERROR code, e.g. "Invalid data found when processing input".
inline std::string ErrorText(int code) {
  char buffer[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, buffer, sizeof(buffer));
  return buffer;
}

// Silences FFmpeg's own logging once per process: expcap reports failures through expcap::Error,
// and the CLI's stderr stays for the progress bar and one-line errors.
void QuietLogging();

}  // namespace expcap::capture::ffmpeg
