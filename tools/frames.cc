#include "frames.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

extern "C" {
#include <libavutil/log.h>
}

#include "annotated_pair.h"
#include "luma_video.h"

namespace mvfilter {
namespace tools {
namespace fs = std::filesystem;
namespace {

bool is_image_file(const fs::path& p) {
  const std::string ext = lower_case_extension(p.string());
  static const char* const kImages[] = {".png", ".jpg",  ".jpeg", ".bmp",
                                        ".tif", ".tiff", ".ppm",  ".pgm"};
  return std::find(std::begin(kImages), std::end(kImages), ext) != std::end(kImages);
}

std::string size_text(const cv::Size& s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

// FFmpeg's own messages (a damaged stream gives hundreds of "Invalid NAL unit size" lines) are
// counted here instead of printed; the first one is kept for the summary. FFmpeg calls this from
// its decoding threads, and the log callback is global to the process.
std::atomic<int> g_decoder_messages{0};
std::mutex g_first_message_mutex;
std::string g_first_message;

void count_decoder_message(void* avcl, int level, const char* fmt, va_list args) {
  if (level > AV_LOG_ERROR) return;  // what FFmpeg would print at OpenCV's level
  if (g_decoder_messages.fetch_add(1) > 0) return;
  char text[512];
  std::vsnprintf(text, sizeof(text), fmt, args);
  std::string message(text);
  while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) message.pop_back();
  const AVClass* avc = avcl != nullptr ? *static_cast<AVClass**>(avcl) : nullptr;
  const char* from = avc != nullptr && avc->item_name != nullptr ? avc->item_name(avcl) : nullptr;
  if (from != nullptr && std::string(from) != "NULL") message = from + (": " + message);
  std::lock_guard<std::mutex> lock(g_first_message_mutex);
  g_first_message = message;
}

// Takes FFmpeg's log over, unless the user asked OpenCV for FFmpeg's messages.
void count_decoder_messages() {
  if (std::getenv("OPENCV_FFMPEG_DEBUG") != nullptr ||
      std::getenv("OPENCV_FFMPEG_LOGLEVEL") != nullptr)
    return;
  av_log_set_callback(count_decoder_message);
}

}  // namespace

std::string decoder_messages_summary() {
  const int n = g_decoder_messages.load();
  if (n == 0) return std::string();
  std::lock_guard<std::mutex> lock(g_first_message_mutex);
  return "FFmpeg reported " + std::to_string(n) + (n == 1 ? " error" : " errors") +
         " while decoding (the first: \"" + g_first_message + "\")";
}

std::string lower_case_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

FrameReader::~FrameReader() = default;

FrameReader::FrameReader(const std::string& path, bool grey) : path_(path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw FormatError(path, 0, "no such file or folder");
  if (fs::is_directory(path, ec)) {
    for (const fs::directory_entry& e : fs::directory_iterator(path, ec))
      if (e.is_regular_file() && is_image_file(e.path())) files_.push_back(e.path().string());
    std::sort(files_.begin(), files_.end());
    if (files_.empty())
      throw FormatError(path, 0, "the folder holds no image (.png, .jpg, .bmp, .tif, .ppm)");
    count_ = static_cast<int>(files_.size());
    return;
  }
  count_decoder_messages();
  if (grey) {
    // As many decoding threads as OpenCV's FFmpeg backend starts.
    luma_ = LumaVideo::open(path, cv::getNumberOfCPUs());
    if (luma_ != nullptr) {
      count_ = luma_->count();
      if (luma_->fps() > 0.0 && luma_->fps() < 1000.0) fps_ = luma_->fps();
      return;
    }
  }
  if (!video_.open(path, cv::CAP_FFMPEG) || !video_.isOpened())
    throw FormatError(path, 0, "cannot open the video at frame 0 (not a video, or corrupt)");
  count_ = static_cast<int>(video_.get(cv::CAP_PROP_FRAME_COUNT));
  const double fps = video_.get(cv::CAP_PROP_FPS);
  if (fps > 0.0 && fps < 1000.0) fps_ = fps;
}

std::string FrameReader::name(int i) const {
  if (!files_.empty() && i >= 0 && i < static_cast<int>(files_.size()))
    return fs::path(files_[static_cast<std::size_t>(i)]).filename().string();
  return "frame " + std::to_string(i);
}

FrameReader::Outcome FrameReader::next(cv::Mat* frame, std::string* why, cv::Mat* colour) {
  if (!files_.empty()) {
    if (index_ + 1 >= count_) return Outcome::kEnd;
    ++index_;
    const std::string& file = files_[static_cast<std::size_t>(index_)];
    *frame = cv::imread(file, cv::IMREAD_COLOR);
    if (frame->empty()) {
      *why = fs::path(file).filename().string() + " cannot be decoded (corrupt or not an image)";
      return Outcome::kSkipped;
    }
    if (colour != nullptr) *colour = *frame;
  } else {
    ++index_;
    bool read = false;
    if (luma_ != nullptr) {
      try {
        read = luma_->next(frame, colour);
      } catch (const std::runtime_error& e) {
        throw FormatError(path_, 0, "frame " + std::to_string(index_) + ": " + e.what());
      }
    } else {
      read = video_.read(*frame);
      if (read && colour != nullptr) *colour = *frame;
    }
    if (!read || frame->empty()) {
      if (index_ >= count_) return Outcome::kEnd;
      // FFmpeg's decoder already steps over packets it cannot decode, so a read that fails
      // before the announced count means the data ended: a truncated file. (Seeking past that
      // point gives back the last decodable frames again, not the missing ones.)
      const std::string last = index_ > 0
                                   ? "the last frame decoded is " + std::to_string(index_ - 1)
                                   : "no frame decodes";
      const std::string ffmpeg = decoder_messages_summary();
      throw FormatError(path_, 0,
                        "truncated: frame " + std::to_string(index_) + " of the " +
                            std::to_string(count_) +
                            " its container announces cannot be decoded; " + last +
                            (ffmpeg.empty() ? "" : "; " + ffmpeg));
    }
  }
  if (size_.empty()) size_ = frame->size();
  if (frame->size() != size_) {
    *why =
        name(index_) + " is " + size_text(frame->size()) + ", the first frame " + size_text(size_);
    return Outcome::kSkipped;
  }
  return Outcome::kFrame;
}

}  // namespace tools
}  // namespace mvfilter
