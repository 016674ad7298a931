#include "luma_video.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <utility>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/display.h>
#include <libavutil/pixdesc.h>
#include <libswscale/swscale.h>
}

namespace mvfilter {
namespace tools {
namespace {

// Whether frames of `format` carry 8-bit luma, one byte per pixel, in their first plane, and
// whether its values span [0, 255] (JPEG's yuvj* formats and grey) rather than video's [16, 235].
bool luma_plane(int format, bool* full_range) {
  const AVPixFmtDescriptor* d = av_pix_fmt_desc_get(static_cast<AVPixelFormat>(format));
  if (d == nullptr ||
      (d->flags & (AV_PIX_FMT_FLAG_RGB | AV_PIX_FMT_FLAG_PAL | AV_PIX_FMT_FLAG_BITSTREAM |
                   AV_PIX_FMT_FLAG_HWACCEL | AV_PIX_FMT_FLAG_BAYER | AV_PIX_FMT_FLAG_FLOAT)) != 0)
    return false;
  const AVComponentDescriptor& y = d->comp[0];
  if (y.plane != 0 || y.depth != 8 || y.step != 1 || y.shift != 0 || y.offset != 0) return false;
  const std::string name = d->name;
  *full_range = d->nb_components <= 2 || name.rfind("yuvj", 0) == 0;  // grey, grey + alpha
  return true;
}

// Video's luma range [16, 235] stretched to [0, 255], rounded: the range of libswscale's BGR.
cv::Mat stretch_table() {
  cv::Mat t(1, 256, CV_8U);
  for (int v = 0; v < 256; ++v)
    t.at<unsigned char>(v) =
        cv::saturate_cast<unsigned char>(std::lround((v - 16) * 255.0 / 219.0));
  return t;
}

// Frames the decoder may fail to make while it gives out what it holds, before reading ends.
constexpr int kMaxDrainErrors = 64;

double rational(AVRational r) { return r.den != 0 ? static_cast<double>(r.num) / r.den : 0.0; }

}  // namespace

struct LumaVideo::Av {
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVPacket* packet = nullptr;
  AVFrame* frame = nullptr;
  int stream = -1;
  bool draining = false;  // the container has no packet left; the decoder gives what it holds
  int drain_errors = 0;
  cv::Mat stretch = stretch_table();
  SwsContext* to_bgr = nullptr;  // made at the first colour copy
  ~Av() {
    sws_freeContext(to_bgr);
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&codec);
    avformat_close_input(&format);
  }
};

LumaVideo::LumaVideo(std::unique_ptr<Av> av) : av_(std::move(av)) {}
LumaVideo::~LumaVideo() = default;

std::unique_ptr<LumaVideo> LumaVideo::open(const std::string& path, int threads) {
  auto av = std::make_unique<Av>();
  if (avformat_open_input(&av->format, path.c_str(), nullptr, nullptr) < 0) return nullptr;
  if (avformat_find_stream_info(av->format, nullptr) < 0) return nullptr;
  const AVCodec* decoder = nullptr;
  av->stream = av_find_best_stream(av->format, AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
  if (av->stream < 0 || decoder == nullptr) return nullptr;
  AVStream* stream = av->format->streams[av->stream];
  bool full_range = false;
  if (!luma_plane(stream->codecpar->format, &full_range)) return nullptr;
  std::size_t matrix_size = 0;
  const std::uint8_t* matrix =
      av_stream_get_side_data(stream, AV_PKT_DATA_DISPLAYMATRIX, &matrix_size);
  if (matrix != nullptr && matrix_size >= 9 * sizeof(std::int32_t)) {
    const double degrees = av_display_rotation_get(reinterpret_cast<const std::int32_t*>(matrix));
    if (std::isfinite(degrees) && std::abs(degrees) > 0.5) return nullptr;
  }
  av->codec = avcodec_alloc_context3(decoder);
  if (av->codec == nullptr || avcodec_parameters_to_context(av->codec, stream->codecpar) < 0)
    return nullptr;
  av->codec->thread_count = std::max(threads, 1);
  if (avcodec_open2(av->codec, decoder, nullptr) < 0) return nullptr;
  av->packet = av_packet_alloc();
  av->frame = av_frame_alloc();
  if (av->packet == nullptr || av->frame == nullptr) return nullptr;

  std::unique_ptr<LumaVideo> video(new LumaVideo(std::move(av)));
  const AVFormatContext* format = video->av_->format;
  video->fps_ = rational(av_guess_frame_rate(video->av_->format, stream, nullptr));
  if (stream->nb_frames > 0) {
    video->count_ = static_cast<int>(stream->nb_frames);
  } else {
    double seconds = static_cast<double>(format->duration) / AV_TIME_BASE;
    if (!(seconds > 0.0))
      seconds = static_cast<double>(stream->duration) * rational(stream->time_base);
    video->count_ = static_cast<int>(std::floor(seconds * video->fps_ + 0.5));
  }
  return video;
}

bool LumaVideo::copy_luma(cv::Mat* grey) {
  const AVFrame* f = av_->frame;
  bool full_range = false;
  if (!luma_plane(f->format, &full_range)) return false;
  const cv::Mat y(f->height, f->width, CV_8UC1, f->data[0],
                  static_cast<std::size_t>(f->linesize[0]));
  if (full_range)
    y.copyTo(*grey);
  else
    cv::LUT(y, av_->stretch, *grey);
  return true;
}

void LumaVideo::convert_colour(cv::Mat* colour) {
  const AVFrame* f = av_->frame;
  av_->to_bgr = sws_getCachedContext(av_->to_bgr, f->width, f->height,
                                     static_cast<AVPixelFormat>(f->format), f->width, f->height,
                                     AV_PIX_FMT_BGR24, SWS_BICUBIC, nullptr, nullptr, nullptr);
  if (av_->to_bgr == nullptr)
    throw std::runtime_error("libswscale cannot convert the frame to BGR");
  colour->create(f->height, f->width, CV_8UC3);
  std::uint8_t* planes[1] = {colour->data};
  const int strides[1] = {static_cast<int>(colour->step[0])};
  sws_scale(av_->to_bgr, f->data, f->linesize, 0, f->height, planes, strides);
}

bool LumaVideo::next(cv::Mat* grey, cv::Mat* colour) {
  for (;;) {
    const int received = avcodec_receive_frame(av_->codec, av_->frame);
    if (received == 0) {
      const bool copied = copy_luma(grey);
      if (copied && colour != nullptr) convert_colour(colour);
      const int format = av_->frame->format;
      av_frame_unref(av_->frame);
      if (!copied) {
        const char* name = av_get_pix_fmt_name(static_cast<AVPixelFormat>(format));
        throw std::runtime_error(std::string("a frame in pixel format ") +
                                 (name != nullptr ? name : "unknown") +
                                 ", which has no 8-bit luma plane");
      }
      return true;
    }
    if (received == AVERROR_EOF) return false;
    // Anything but "send more input" is a frame the decoder could not make: it is stepped over.
    if (av_->draining) {
      if (received == AVERROR(EAGAIN) || ++av_->drain_errors > kMaxDrainErrors) return false;
      continue;
    }
    if (av_read_frame(av_->format, av_->packet) < 0) {
      av_->draining = true;
      avcodec_send_packet(av_->codec, nullptr);
      continue;
    }
    if (av_->packet->stream_index == av_->stream) avcodec_send_packet(av_->codec, av_->packet);
    av_packet_unref(av_->packet);
  }
}

}  // namespace tools
}  // namespace mvfilter
