// mvfilter_track VIDEO|FRAME_FOLDER --K K.txt [--mask M.png] [--scale S] [--out frames.jsonl]
//                [--matches] [--video out.mp4] [--features N] [...]; --help
//
// The sequence front end (sequence.h) on a video or a folder of frames: each frame is detected
// once, on a second thread while the previous frame is matched and selected, compared with a
// reference frame, and written as one JSON line.
//
// Without --video, detection is the pipeline's slowest stage and, with FFmpeg's decoding threads,
// keeps about 1.5 of two cores busy. The main thread then runs at a lower priority (nice +10)
// than the reader: matching and selection take the CPU that the reader leaves, instead of taking
// turns with it. The queue bounds how far the reader runs ahead (kQueuedFrames below).
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>
#include <vector>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#ifdef __linux__
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

#include "annotated_pair.h"
#include "cli.h"
#include "drawing.h"
#include "frames.h"
#include "mvfilter/sequence.h"
#include "report.h"

namespace mvfilter {
namespace tools {
namespace {

using Clock = std::chrono::steady_clock;

// The queue between the reader and the main thread, in frames. Matching and selection take from
// under 2 to over 16 ms a frame (endo.mp4 at 640x360), reading and detection 4-13 ms: with room
// for a few frames only, the reader waits for the main thread after the slow frames, and the
// main thread for the reader after the fast ones (docs/video.md has the measurements). An item
// without an image holds a frame's features, about 120 kB at 2000 keypoints. With --video the
// items hold images and the main thread is the slowest stage: a deeper queue would only hold
// more of them.
constexpr std::size_t kQueuedFrames = 32;
constexpr std::size_t kQueuedFramesWithImages = 3;

// One frame read, scaled and detected by the reader thread.
struct Item {
  FrameReader::Outcome outcome = FrameReader::Outcome::kEnd;
  int index = 0;
  std::string why;  // kSkipped: the reason
  cv::Mat image;    // the scaled frame (for --video)
  OrbFeatures features;
  double read_ms = 0, detect_ms = 0;
  std::exception_ptr error;  // the reader failed; rethrown in order
};

// A queue of at most `capacity` items between the reader thread and the main thread.
class ItemQueue {
 public:
  explicit ItemQueue(std::size_t capacity) : capacity_(capacity) {}
  void push(Item item) {
    std::unique_lock<std::mutex> lock(mutex_);
    not_full_.wait(lock, [&] { return items_.size() < capacity_ || closed_; });
    if (closed_) return;
    items_.push_back(std::move(item));
    not_empty_.notify_one();
  }
  Item pop() {
    std::unique_lock<std::mutex> lock(mutex_);
    not_empty_.wait(lock, [&] { return !items_.empty(); });
    Item item = std::move(items_.front());
    items_.pop_front();
    not_full_.notify_one();
    return item;
  }
  void close() {  // the consumer stops early: the reader's pushes return at once
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    not_full_.notify_all();
  }

 private:
  std::size_t capacity_;
  std::mutex mutex_;
  std::condition_variable not_full_, not_empty_;
  std::deque<Item> items_;
  bool closed_ = false;
};

struct ReaderSettings {
  double scale = 1.0;
  int max_frames = 0;  // 0 = all
  MatchingOptions matching;
  cv::Mat mask;  // at the original size; scaled here
};

// The reader thread: frames in order, grey, scaled, detected; an item per frame, then kEnd.
void read_frames(FrameReader* reader, const ReaderSettings& settings, bool keep_images,
                 ItemQueue* queue) {
  cv::Mat mask;
  // Without the images for --video, the frame buffers are reused from frame to frame: a new
  // 720p frame costs its page faults every time.
  cv::Mat frame, colour, full_grey, scaled_grey;
  try {
    for (int n = 0; settings.max_frames == 0 || n < settings.max_frames; ++n) {
      Item item;
      if (keep_images) frame = colour = cv::Mat();  // the queued item may share them
      auto start = Clock::now();
      item.outcome = reader->next(&frame, &item.why, keep_images ? &colour : nullptr);
      item.index = reader->index();
      if (item.outcome == FrameReader::Outcome::kFrame) {
        cv::Mat grey;
        if (frame.channels() == 3) {
          cv::cvtColor(frame, full_grey, cv::COLOR_BGR2GRAY);
          grey = full_grey;
        } else {
          grey = frame;
        }
        if (settings.scale < 1.0) {
          cv::resize(grey, scaled_grey, cv::Size(), settings.scale, settings.scale, cv::INTER_AREA);
          grey = scaled_grey;
        }
        if (!settings.mask.empty() && mask.empty()) {
          if (settings.mask.size() != frame.size())
            throw FormatError("--mask", 0,
                              "the mask is " + std::to_string(settings.mask.cols) + "x" +
                                  std::to_string(settings.mask.rows) + ", the frames " +
                                  std::to_string(frame.cols) + "x" + std::to_string(frame.rows));
          cv::resize(settings.mask, mask, grey.size(), 0, 0, cv::INTER_NEAREST);
        }
        item.read_ms = ms_since(start);
        start = Clock::now();
        item.features = detect_orb(grey, settings.matching, mask);
        item.detect_ms = ms_since(start);
        if (keep_images) {  // the frame in colour, at the detection scale
          if (settings.scale < 1.0)
            cv::resize(colour, item.image, grey.size(), 0, 0, cv::INTER_AREA);
          else
            item.image = colour;
        }
      }
      const bool end = item.outcome == FrameReader::Outcome::kEnd;
      queue->push(std::move(item));
      if (end) return;
    }
    queue->push(Item{});  // --frames reached
  } catch (...) {
    Item item;
    item.error = std::current_exception();
    queue->push(std::move(item));
  }
}

// Lowers the calling thread's priority by `steps` nice levels (Linux; elsewhere nothing). A
// failure changes only the scheduling, so it is ignored.
void lower_this_thread_priority(int steps) {
#ifdef __linux__
  const auto tid = static_cast<id_t>(syscall(SYS_gettid));
  errno = 0;
  const int nice = getpriority(PRIO_PROCESS, tid);
  if (errno == 0) (void)setpriority(PRIO_PROCESS, tid, std::min(nice + steps, 19));
#else
  (void)steps;
#endif
}

// The drawing of one frame: motion vectors from the reference on this frame, by verdict, padded
// or cropped to the video's size.
cv::Mat draw_frame(const cv::Mat& image, const FrameResult& r, const std::string& title,
                   cv::Size* size) {
  cv::Mat picture;
  if (r.reference < 0) {
    picture = draw_matches(cv::Mat(), image, {}, {}, by_verdict({}, {}), title, DrawView::kFlow);
  } else {
    const Selection& s = r.selection;
    picture = draw_matches(cv::Mat(), image, r.matches.x_a, r.matches.x_b,
                           by_verdict(s.verdicts, s.inlier_mask), title, DrawView::kFlow);
  }
  if (size->empty()) *size = picture.size();
  cv::Mat canvas(*size, CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Rect roi(0, 0, std::min(size->width, picture.cols),
                     std::min(size->height, picture.rows));
  picture(roi).copyTo(canvas(roi));
  return canvas;
}

int fourcc_for(const std::string& path) {
  const std::string ext = lower_case_extension(path);
  if (ext == ".mp4" || ext == ".m4v" || ext == ".mov")
    return cv::VideoWriter::fourcc('m', 'p', '4', 'v');
  if (ext == ".avi" || ext == ".mkv") return cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
  throw UsageError("--video: " + path + ": the extension names no video format (.mp4, .avi, .mkv)");
}

int run(int argc, char** argv) {
  CLI::App app(
      "The sequence front end on a video or a folder of frames (name order): each frame is\n"
      "detected once, compared with the newest earlier frame (within --max-age) whose pair can\n"
      "run the motion-vector test, and written as one JSON line, flushed at once.\n"
      "Exit codes: 0 done, 2 bad input or argument (an unreadable or truncated video names the\n"
      "file and the frame), 1 an internal error.",
      "mvfilter_track");
  std::string input, k_path, mask_path, out_path, video_path;
  SelectFlags flags;
  SequenceOptions sequence;
  ReaderSettings reader_settings;
  bool quiet = false, detect_only = false;
  app.add_option("INPUT", input, "a video file, or a folder of frames in name order")->required();
  app.add_option("--K", k_path, "the intrinsics at the frames' full size, 3 rows of 3 numbers")
      ->required();
  app.add_option("--mask", mask_path,
                 "detect features only where MASK (grey, the frames' size) is > 127, eroded by "
                 "15 px so that the rim of an endoscope's field of view gives no corners");
  app.add_option("--scale", reader_settings.scale,
                 "detect, match and select on the frames resized by S in (0, 1]; K is scaled "
                 "with them, and sigma_px and gate_px are in the scaled pixels")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--out", out_path, "one JSON line per frame (docs/json.md), flushed as written");
  app.add_option("--video", video_path,
                 "the frames with each match's motion vector from the reference drawn by verdict "
                 "(.mp4, .avi)");
  app.add_option("--features", sequence.matching.num_features, "ORB features per frame")
      ->capture_default_str();
  app.add_option("--fast", sequence.matching.fast_threshold, "FAST corner threshold, grey levels")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--specular", sequence.matching.specular_level,
                 "detect no keypoint within a few pixels of a pixel this bright or brighter (a "
                 "glint; grey levels, 0 = no such test)")
      ->check(CLI::Range(0, 255))
      ->capture_default_str();
  app.add_option("--radius", sequence.matching.search_radius_px,
                 "match within PX pixels of each feature's position in the reference (scaled "
                 "pixels; 0 = all features)")
      ->capture_default_str();
  app.add_option("--max-age", sequence.max_reference_age,
                 "the oldest reference, in frames back (1 = the previous frame only)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--parallax", sequence.reference_parallax_px,
                 "choose the youngest reference (1, 2, 4, ... frames back, within --max-age) "
                 "whose matches move by a median of PX pixels (scaled pixels; 0 = the previous "
                 "frame first)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--frames", reader_settings.max_frames, "stop after N frames (0 = all)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  FrameJsonOptions record;
  app.add_flag("--matches", record.matches,
               "with --out: each record with a reference also holds its matches, [x_ref, y_ref, "
               "x, y] in the input frame's pixels, and their verdicts");
  bool no_warm_start = false;
  app.add_flag("--no-warm-start", no_warm_start,
               "do not start each pair's RANSAC from the previous pair's pose");
  add_select_flags(&app, &flags);
  app.add_flag("--quiet", quiet, "no progress line on stderr");
  app.add_flag("--detect-only", detect_only,
               "read, scale and detect only, and print the frame rate: the floor that matching, "
               "selection and output add to");
  parse(app, argc, argv);

  sequence.warm_start = !no_warm_start;
  sequence.select = options_from_flags(flags, flags.mode, video_select_options());
  std::string why;
  if (!sequence.validate(&why)) throw UsageError(why);
  if (!(reader_settings.scale > 0.0)) throw UsageError("--scale must be in (0, 1]");
  record.scale = reader_settings.scale;
  record.specular = sequence.matching.specular_level > 0;
  if (record.matches && out_path.empty()) throw UsageError("--matches needs --out");
  if (!out_path.empty()) check_output_path(out_path, "--out");
  const int fourcc = video_path.empty() ? 0 : fourcc_for(video_path);
  if (!video_path.empty()) check_output_path(video_path, "--video");

  Eigen::Matrix3d K = read_intrinsics(k_path);
  const double s = reader_settings.scale;
  // Pixel centres: x_scaled = s (x + 0.5) - 0.5.
  Eigen::Matrix3d scaled_K = K;
  scaled_K.row(0) *= s;
  scaled_K.row(1) *= s;
  scaled_K(0, 2) = s * (K(0, 2) + 0.5) - 0.5;
  scaled_K(1, 2) = s * (K(1, 2) + 0.5) - 0.5;
  if (!mask_path.empty()) {
    cv::Mat mask = cv::imread(mask_path, cv::IMREAD_GRAYSCALE);
    if (mask.empty()) throw FormatError(mask_path, 0, "cannot read the mask image");
    cv::threshold(mask, mask, 127, 255, cv::THRESH_BINARY);
    cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(31, 31)));
    reader_settings.mask = mask;
  }
  reader_settings.matching = sequence.matching;

  // A video's frames come straight from its luma plane, with a colour copy for --video.
  FrameReader reader(input, /*grey=*/true);
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> out(nullptr, &std::fclose);
  if (!out_path.empty()) {
    out.reset(std::fopen(out_path.c_str(), "w"));
    if (!out) throw FormatError(out_path, 0, std::string("cannot write: ") + std::strerror(errno));
  }
  cv::VideoWriter writer;
  cv::Size video_size;

  Sequence track(scaled_K, sequence);
  ItemQueue queue(video_path.empty() ? kQueuedFrames : kQueuedFramesWithImages);
  std::thread reading(read_frames, &reader, std::cref(reader_settings), !video_path.empty(),
                      &queue);
  struct Join {  // the reader thread ends before anything it uses goes away
    std::thread* t;
    ItemQueue* q;
    ~Join() {
      q->close();
      if (t->joinable()) t->join();
    }
  } join{&reading, &queue};
  // Without --video, the reader is the slowest stage (see the top of this file). Drawing and
  // encoding the output video make the main thread the slowest, and it keeps its priority. After
  // the reader and FFmpeg's decoding threads (made when the input was opened) have theirs.
  if (video_path.empty()) lower_this_thread_priority(10);

  const auto start = Clock::now();
  auto last_progress = start;
  int done = 0, skipped = 0;
  std::vector<int> reader_index;  // per frame fed to the sequence: its index in the input
  const int expected = reader_settings.max_frames > 0
                           ? std::min(reader_settings.max_frames, reader.count())
                           : reader.count();
  const auto progress = [&](bool final) {
    if (quiet) return;
    const double seconds = ms_since(start) / 1000.0;
    const double fps = seconds > 0 ? done / seconds : 0.0;
    const double eta = fps > 0 && expected > done ? (expected - done) / fps : 0.0;
    std::fprintf(stderr, "\rmvfilter_track: %d/%d frames, %.1f fps, ETA %.0f s   ", done, expected,
                 fps, eta);
    if (final) std::fprintf(stderr, "\n");
  };
  for (;;) {
    Item item = queue.pop();
    if (item.error) std::rethrow_exception(item.error);
    if (item.outcome == FrameReader::Outcome::kEnd) break;
    ++done;
    if (item.outcome == FrameReader::Outcome::kSkipped) {
      ++skipped;
      std::fprintf(stderr, "%smvfilter_track: %s: skipped: %s\n", quiet ? "" : "\n", input.c_str(),
                   item.why.c_str());
      if (out) {
        const Json j = {{"frame", item.index}, {"skipped", item.why}};
        std::fprintf(out.get(), "%s\n", j.dump().c_str());
        std::fflush(out.get());
      }
      continue;
    }
    if (detect_only) {
      if (ms_since(last_progress) > 500) progress(false), last_progress = Clock::now();
      continue;
    }
    FrameResult r = track.add(std::move(item.features));
    // The sequence counts the frames it was fed; the records count every frame read.
    reader_index.push_back(item.index);
    r.frame = item.index;
    if (r.reference >= 0) r.reference = reader_index[static_cast<std::size_t>(r.reference)];
    const auto write_start = Clock::now();
    if (!video_path.empty()) {
      const std::string title =
          reader.name(item.index) +
          (r.reference < 0 ? std::string() : " <- " + reader.name(r.reference)) + ", " +
          to_string(r.selection.status);
      const cv::Mat picture = draw_frame(item.image, r, title, &video_size);
      if (!writer.isOpened() &&
          !writer.open(video_path, cv::CAP_FFMPEG, fourcc, reader.fps(), video_size, true))
        throw FormatError(video_path, 0, "cannot write the video (no encoder for its format)");
      writer.write(picture);
    }
    if (out) {
      const std::string line =
          frame_json(r, FrameTimes{item.read_ms, item.detect_ms, ms_since(write_start)}, record)
              .dump();
      std::fprintf(out.get(), "%s\n", line.c_str());
      if (std::fflush(out.get()) != 0)
        throw FormatError(out_path, 0, std::string("write failed: ") + std::strerror(errno));
    }
    if (ms_since(last_progress) > 500) progress(false), last_progress = Clock::now();
  }
  progress(true);
  const std::string ffmpeg = decoder_messages_summary();
  if (!ffmpeg.empty())
    std::fprintf(stderr, "mvfilter_track: %s: %s\n", input.c_str(), ffmpeg.c_str());
  const double seconds = ms_since(start) / 1000.0;
  if (detect_only) {
    std::printf("%d frames read, scaled and detected in %.2f s: %.1f fps\n", done, seconds,
                done / seconds);
    return kExitOk;
  }
  const SequenceStats& st = track.stats();
  std::printf(
      "%d frames (%d skipped), %d pairs, %d with the motion-vector test (%.1f %%); flicker %.4f "
      "(%lld of %lld tracked keypoints flipped); %.2f s, %.1f fps\n",
      done, skipped, st.pairs, st.motion_vector_pairs,
      st.pairs > 0 ? 100.0 * st.motion_vector_pairs / st.pairs : 0.0, st.flicker(),
      static_cast<long long>(st.flipped), static_cast<long long>(st.tracked), seconds,
      done / seconds);
  return kExitOk;
}

}  // namespace
}  // namespace tools
}  // namespace mvfilter

int main(int argc, char** argv) {
#ifdef __GLIBC__
  // Every frame's ORB pyramids (and the detection mask's) are allocated and freed again. With
  // glibc's default thresholds blocks of that size are mapped and unmapped, or trimmed from the
  // reader thread's arena, on every frame, and faulted in again on the next: with the glint mask
  // that halved the detection rate (endo.mp4 at 640x360, --detect-only).
  // Keeping them in the heap costs at most the trim threshold in resident memory.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 64 << 20);
#endif
  return mvfilter::tools::run_tool("mvfilter_track", mvfilter::tools::run, argc, argv);
}
