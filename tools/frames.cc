#include "frames.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "annotated_pair.h"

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

}  // namespace

std::string lower_case_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

FrameReader::FrameReader(const std::string& path) : path_(path) {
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

FrameReader::Outcome FrameReader::next(cv::Mat* frame, std::string* why) {
  if (!files_.empty()) {
    if (index_ + 1 >= count_) return Outcome::kEnd;
    ++index_;
    const std::string& file = files_[static_cast<std::size_t>(index_)];
    *frame = cv::imread(file, cv::IMREAD_COLOR);
    if (frame->empty()) {
      *why = fs::path(file).filename().string() + " cannot be decoded (corrupt or not an image)";
      return Outcome::kSkipped;
    }
  } else {
    ++index_;
    if (!video_.read(*frame) || frame->empty()) {
      if (index_ >= count_) return Outcome::kEnd;
      // A frame the decoder cannot give: corrupt in the middle when a later one decodes,
      // truncated when none does.
      if (video_.set(cv::CAP_PROP_POS_FRAMES, index_ + 1) && video_.read(*frame) &&
          !frame->empty()) {
        *why = "frame " + std::to_string(index_) + " cannot be decoded";
        video_.set(cv::CAP_PROP_POS_FRAMES, index_ + 1);
        return Outcome::kSkipped;
      }
      throw FormatError(path_, 0,
                        "truncated: frame " + std::to_string(index_) + " of the " +
                            std::to_string(count_) + " its container announces cannot be decoded");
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
