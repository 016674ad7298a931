// The frames of a video file (OpenCV videoio, FFmpeg backend; or, for grey frames, FFmpeg's
// decoder directly: luma_video.h) or of a folder of images in name order, one at a time: a
// corrupt image of a folder is reported and skipped, a truncated video ends with an error.
#ifndef MVFILTER_TOOLS_FRAMES_H_
#define MVFILTER_TOOLS_FRAMES_H_

#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

namespace mvfilter {
namespace tools {

// One line on FFmpeg's decoding errors since the first video was opened ("FFmpeg reported N
// errors while decoding (the first: ...)"), which FFmpeg itself then does not print; empty when
// there were none. With OPENCV_FFMPEG_DEBUG or OPENCV_FFMPEG_LOGLEVEL set, FFmpeg prints its
// messages as OpenCV has it do, and they are not counted.
std::string decoder_messages_summary();

// The extension of `path` in lower case, with its dot (".png"); empty without one.
std::string lower_case_extension(const std::string& path);

class LumaVideo;

class FrameReader {
 public:
  // A video file, or a folder whose image files (.png, .jpg, .jpeg, .bmp, .tif, .tiff, .ppm,
  // .pgm) are the frames in name order. Throws FormatError when the path does not exist, the
  // video cannot be opened, or the folder holds no image.
  // grey: frames of a video come as grey images decoded straight from their luma plane
  // (luma_video.h), when the stream has one; otherwise, and for folders, as OpenCV decodes them.
  explicit FrameReader(const std::string& path, bool grey = false);
  ~FrameReader();

  enum class Outcome {
    kFrame,    // *frame holds the next frame (8-bit BGR or grey)
    kSkipped,  // the next image of a folder is corrupt or of another size (a video frame of
               // another size too); *why says so, reading goes on
    kEnd,      // no frame left
  };
  // The next frame. Throws FormatError, naming the file, the frame and the last frame decoded,
  // when a video ends before the frame count its container announces (a truncated file): no
  // frame past the last decodable one is returned. `colour` (optional) receives the frame in BGR
  // when *frame is a grey reader's grey frame of a video, and *frame itself otherwise.
  Outcome next(cv::Mat* frame, std::string* why, cv::Mat* colour = nullptr);

  int index() const { return index_; }  // the index of the frame last returned or skipped
  int count() const { return count_; }  // the frames announced (video) or found (folder)
  double fps() const { return fps_; }   // the video's frame rate; 25 for a folder
  bool is_video() const { return video_.isOpened() || luma_ != nullptr; }
  // Where frame i comes from: its file name, or "frame i" of the video.
  std::string name(int i) const;

 private:
  std::string path_;
  cv::VideoCapture video_;
  std::unique_ptr<LumaVideo> luma_;  // the video, when it is read as grey
  std::vector<std::string> files_;
  cv::Size size_;  // the first frame's size; later frames must match
  int index_ = -1;
  int count_ = 0;
  double fps_ = 25.0;
};

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_FRAMES_H_
