// A video file's frames decoded straight to grey, with FFmpeg's libavformat and libavcodec (and
// libswscale for a colour copy to draw on).
//
// ORB runs on grey images. OpenCV's VideoCapture converts each decoded frame to BGR (libswscale)
// and the caller converts that back to grey; for the YUV formats that video codecs produce, the
// grey image is already there, as the luma plane Y. This decoder copies that plane out instead,
// and both colour conversions go (docs/video.md, Speed, has what that gives mvfilter_track).
//
// The grey levels are Y stretched from the limited range [16, 235] of video to [0, 255] (formats
// of full range, FFmpeg's yuvj* and grey, keep their values). The luma weights of BT.601 are the
// ones both conversions use, so cvtColor(BGR2GRAY) on OpenCV's BGR frame is the same up to the
// rounding of libswscale's fixed-point arithmetic: about a grey level darker, and a few pixels in
// a thousand, in saturated colours that clip in BGR, more than 2 levels apart (the test
// LumaVideoGivesOpenCvsGreyFrames bounds the contrast, the offset and the scatter). ORB compares
// grey levels with each other, so an offset does not move its keypoints.
//
// open() declines (returns null) what it does not decode as OpenCV would: a stream without an
// 8-bit luma plane (RGB, 10-bit, palette formats), or one whose display matrix rotates the
// picture (OpenCV turns those upright). The caller then reads with OpenCV.
#ifndef MVFILTER_TOOLS_LUMA_VIDEO_H_
#define MVFILTER_TOOLS_LUMA_VIDEO_H_

#include <memory>
#include <opencv2/core.hpp>
#include <string>

namespace mvfilter {
namespace tools {

class LumaVideo {
 public:
  // The video's first video stream, decoded on `threads` threads (as many as OpenCV uses); null
  // when it cannot be opened or is declined (see above).
  static std::unique_ptr<LumaVideo> open(const std::string& path, int threads);
  ~LumaVideo();
  LumaVideo(const LumaVideo&) = delete;
  LumaVideo& operator=(const LumaVideo&) = delete;

  // The next frame as 8-bit grey at full range, into *grey (its buffer reused when it has the
  // size), and, when `colour` is given, as 8-bit BGR into *colour (libswscale's conversion, as
  // OpenCV's reader makes it), for drawing. False when no frame is left: the stream ended, or its
  // data did (a truncated file). Packets the decoder rejects are stepped over.
  bool next(cv::Mat* grey, cv::Mat* colour = nullptr);

  // The frames the container announces (its frame count, or its duration times the frame rate
  // when it has none), as cv::CAP_PROP_FRAME_COUNT reads them; and the frame rate (0 unknown).
  int count() const { return count_; }
  double fps() const { return fps_; }

 private:
  struct Av;
  explicit LumaVideo(std::unique_ptr<Av> av);
  // The frame in av_->frame to *grey; false when its pixel format has no 8-bit luma plane.
  bool copy_luma(cv::Mat* grey);
  // The frame in av_->frame to *colour, in BGR.
  void convert_colour(cv::Mat* colour);

  std::unique_ptr<Av> av_;
  int count_ = 0;
  double fps_ = 0.0;
};

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_LUMA_VIDEO_H_
