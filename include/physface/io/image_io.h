#pragma once
// PNG files, image comparison and video output for rendered frames.
#include <memory>
#include <string>

#include "physface/core/status.h"
#include "physface/render/image.h"

namespace physface {

/// Writes `image` as an 8-bit RGB PNG. The data goes to a temporary file in the same directory,
/// which is then renamed over `path`, so a reader never sees a half-written PNG. Fails with a
/// message naming the path when the image is empty or inconsistent, or the directory is missing
/// or not writable; no file is left behind on failure.
Status write_png(const std::string& path, const Image& image);

/// Reads a PNG (or any format OpenCV decodes) into a top-down RGB8 image.
Status read_png(const std::string& path, Image* image);

/// Peak signal-to-noise ratio in dB over all channels (peak 255). Identical images give
/// +infinity; images of different sizes give 0.
double psnr(const Image& a, const Image& b);

/// Writes a sequence of equally sized frames as a video (".mp4": MPEG-4 part 2 "mp4v",
/// ".avi": Motion-JPEG). When no codec opens, or the path has another extension, the frames are
/// written as numbered PNGs (frame_000000.png, ...) into a directory instead: for "out.mp4"
/// that is "out_frames/", for any other path the path itself.
class VideoSink {
 public:
  enum class Kind { video, png_frames };

  /// Opens the sink for frames of width x height at `fps` frames per second. `fourcc` (four
  /// characters) overrides the codec picked from the extension. Returns nullptr and sets
  /// *status when neither a video nor the frame directory can be opened.
  static std::unique_ptr<VideoSink> open(const std::string& path, double fps, int width, int height,
                                         Status* status, const std::string& fourcc = "");
  ~VideoSink();
  VideoSink(const VideoSink&) = delete;
  VideoSink& operator=(const VideoSink&) = delete;

  /// Appends one frame; it must have the size given to open().
  Status write(const Image& frame);
  /// Finishes the file (also done by the destructor). Further writes fail.
  Status close();
  /// Stops and removes what was written (a video or GIF file; PNG frames stay): a run that fails
  /// part-way leaves no partial clip.
  void abandon();

  Kind kind() const;
  /// The video file or the frame directory actually written.
  const std::string& output_path() const;
  /// One line saying what is written where, and why PNG frames were used if they were.
  const std::string& description() const;
  int frames_written() const;

 private:
  struct Impl;
  explicit VideoSink(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace physface
