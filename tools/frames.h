// The frames of a video file (OpenCV videoio, FFmpeg backend) or of a folder of images in name
// order, one at a time, with corrupt frames reported rather than fatal.
#ifndef MVFILTER_TOOLS_FRAMES_H_
#define MVFILTER_TOOLS_FRAMES_H_

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

namespace mvfilter {
namespace tools {

// The extension of `path` in lower case, with its dot (".png"); empty without one.
std::string lower_case_extension(const std::string& path);

class FrameReader {
 public:
  // A video file, or a folder whose image files (.png, .jpg, .jpeg, .bmp, .tif, .tiff, .ppm,
  // .pgm) are the frames in name order. Throws FormatError when the path does not exist, the
  // video cannot be opened, or the folder holds no image.
  explicit FrameReader(const std::string& path);

  enum class Outcome {
    kFrame,    // *frame holds the next frame (8-bit BGR or grey)
    kSkipped,  // the next frame is corrupt or of another size; *why says so, reading goes on
    kEnd,      // no frame left
  };
  // The next frame. Throws FormatError, naming the file and the frame, when a video ends before
  // the frame count its container announces (a truncated file).
  Outcome next(cv::Mat* frame, std::string* why);

  int index() const { return index_; }  // the index of the frame last returned or skipped
  int count() const { return count_; }  // the frames announced (video) or found (folder)
  double fps() const { return fps_; }   // the video's frame rate; 25 for a folder
  bool is_video() const { return video_.isOpened(); }
  // Where frame i comes from: its file name, or "frame i" of the video.
  std::string name(int i) const;

 private:
  std::string path_;
  cv::VideoCapture video_;
  std::vector<std::string> files_;
  cv::Size size_;  // the first frame's size; later frames must match
  int index_ = -1;
  int count_ = 0;
  double fps_ = 25.0;
};

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_FRAMES_H_
