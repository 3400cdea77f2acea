// PNG and video output for rendered frames, through OpenCV's codecs.
#include "physface/io/image_io.h"
#include "physface/io/temporary_file.h"
#include "gif_writer_internal.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace physface {
namespace fs = std::filesystem;

namespace {

cv::Mat bgr_of(const Image& image) {
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

fs::path directory_of(const fs::path& path) {
  return path.has_parent_path() ? path.parent_path() : fs::path(".");
}

std::string lower_extension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

}  // namespace

Status write_png(const std::string& path, const Image& image) {
  const std::string what = "cannot write PNG '" + path + "': ";
  if (image.empty()) return Status::error(what + "the image is empty");
  if (!image.is_consistent())
    return Status::error(what + "the image holds " + std::to_string(image.rgb.size()) + " bytes for " +
                         std::to_string(image.width) + "x" + std::to_string(image.height) + " RGB pixels");
  const fs::path target(path);
  const fs::path directory = directory_of(target);
  std::error_code ec;
  if (!fs::exists(directory, ec)) return Status::error(what + "directory '" + directory.string() + "' does not exist");
  if (!fs::is_directory(directory, ec)) return Status::error(what + "'" + directory.string() + "' is not a directory");

  std::vector<std::uint8_t> encoded;
  try {
    if (!cv::imencode(".png", bgr_of(image), encoded)) return Status::error(what + "PNG encoding failed");
  } catch (const cv::Exception& e) {
    return Status::error(what + "PNG encoding failed: " + e.what());
  }

  // next to the target, then renamed over it: readers see the old file or the whole new one
  if (access(directory.c_str(), W_OK) != 0)
    return Status::error(what + "directory '" + directory.string() + "' is not writable (" + std::strerror(errno) + ")");
  if (Status s = write_file_atomically(path, std::string_view(reinterpret_cast<const char*>(encoded.data()), encoded.size())); !s)
    return Status::error(what + s.message.substr(std::min(s.message.size(), path.size() + 2)));
  return Status::success();
}

Status read_png(const std::string& path, Image* image) {
  const std::string what = "cannot read image '" + path + "': ";
  std::error_code ec;
  if (!fs::exists(path, ec)) return Status::error(what + "no such file");
  cv::Mat bgr;
  try {
    bgr = cv::imread(path, cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    return Status::error(what + e.what());
  }
  if (bgr.empty()) return Status::error(what + "not an image OpenCV can decode");
  image->width = bgr.cols;
  image->height = bgr.rows;
  image->rgb.resize(static_cast<std::size_t>(bgr.cols) * bgr.rows * 3);
  cv::Mat rgb(bgr.rows, bgr.cols, CV_8UC3, image->rgb.data());
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return Status::success();
}

double psnr(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height || !a.is_consistent() || !b.is_consistent() || a.empty())
    return 0.0;
  double sum = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    const double d = static_cast<double>(a.rgb[i]) - static_cast<double>(b.rgb[i]);
    sum += d * d;
  }
  if (sum == 0) return std::numeric_limits<double>::infinity();
  const double mse = sum / static_cast<double>(a.rgb.size());
  return 10.0 * std::log10(255.0 * 255.0 / mse);
}

// ---- VideoSink ----

struct VideoSink::Impl {
  Kind kind = Kind::png_frames;
  std::string output;
  std::string description;
  int width = 0, height = 0;
  int frames = 0;
  bool closed = false;
  cv::VideoWriter writer;
  std::unique_ptr<gif_internal::GifStream> gif;
  cv::Mat bgr;
};

VideoSink::VideoSink(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
VideoSink::~VideoSink() { close(); }

std::unique_ptr<VideoSink> VideoSink::open(const std::string& path, double fps, int width, int height,
                                           Status* status, const std::string& fourcc) {
  auto fail = [&](const std::string& message) {
    if (status) *status = Status::error("cannot open video output '" + path + "': " + message);
    return std::unique_ptr<VideoSink>();
  };
  if (width <= 0 || height <= 0) return fail("frame size must be positive");
  if (!(fps > 0) || !std::isfinite(fps)) return fail("fps must be positive");
  if (!fourcc.empty() && fourcc.size() != 4) return fail("fourcc '" + fourcc + "' must have 4 characters");

  auto impl = std::make_unique<Impl>();
  impl->width = width;
  impl->height = height;
  const fs::path target(path);
  const std::string ext = lower_extension(target);
  std::ostringstream fps_text;
  fps_text << fps;

  std::string why_frames;
  fs::path frame_dir = target;
  if (ext == ".gif") {
    std::error_code ec;
    const fs::path directory = directory_of(target);
    if (!fs::is_directory(directory, ec)) return fail("directory '" + directory.string() + "' does not exist");
    Status s;
    impl->gif = gif_internal::GifStream::open(path, width, height, fps, &s);
    if (!impl->gif) return fail(s.message);
    impl->kind = Kind::video;
    impl->output = path;
    impl->description = "animated GIF (" + fps_text.str() + " fps, a palette per frame) at " + path;
    if (status) *status = Status::success();
    return std::unique_ptr<VideoSink>(new VideoSink(std::move(impl)));
  }
  if (ext == ".mp4" || ext == ".avi") {
    // MP4: H.264 (Debian's OpenCV encodes it through FFmpeg's libx264, yuv420p), which browsers and
    // players take; MPEG-4 Part 2 (mp4v) only if that does not open. AVI: Motion JPEG.
    std::vector<std::string> codes;
    if (!fourcc.empty()) codes = {fourcc};
    else if (ext == ".mp4") codes = {"avc1", "mp4v"};
    else codes = {"MJPG"};
    std::error_code ec;
    const fs::path directory = directory_of(target);
    if (!fs::is_directory(directory, ec)) return fail("directory '" + directory.string() + "' does not exist");
    std::string code;
    for (const std::string& c : codes) {
      code = c;
      try {
        impl->writer.open(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc(c[0], c[1], c[2], c[3]), fps,
                          cv::Size(width, height), true);
      } catch (const cv::Exception&) {
        impl->writer.release();
      }
      if (impl->writer.isOpened()) break;
    }
    if (impl->writer.isOpened()) {
      impl->kind = Kind::video;
      impl->output = path;
      const std::string codec = code == "avc1" ? "H.264" : code;
      impl->description = (ext == ".mp4" ? "MP4" : "AVI") + std::string(" video (") + codec + ", " +
                          fps_text.str() + " fps) at " + path;
      if (status) *status = Status::success();
      return std::unique_ptr<VideoSink>(new VideoSink(std::move(impl)));
    }
    why_frames = " (no video codec opened for " + path + " with fourcc " + code + ")";
    frame_dir = target.parent_path() / (target.stem().string() + "_frames");
  }

  // numbered PNG frames in a directory
  std::error_code ec;
  fs::create_directories(frame_dir, ec);
  if (!fs::is_directory(frame_dir, ec)) return fail("cannot create frame directory '" + frame_dir.string() + "'");
  impl->kind = Kind::png_frames;
  impl->output = frame_dir.string();
  impl->description = "PNG frames in " + frame_dir.string() + "/" + why_frames;
  if (status) *status = Status::success();
  return std::unique_ptr<VideoSink>(new VideoSink(std::move(impl)));
}

Status VideoSink::write(const Image& frame) {
  Impl& im = *impl_;
  if (im.closed) return Status::error("video output '" + im.output + "' is closed");
  if (frame.width != im.width || frame.height != im.height || !frame.is_consistent())
    return Status::error("video output '" + im.output + "': frame is " + std::to_string(frame.width) + "x" +
                         std::to_string(frame.height) + ", expected " + std::to_string(im.width) + "x" +
                         std::to_string(im.height));
  if (im.gif) {
    if (Status s = im.gif->write(frame); !s) return s;
  } else if (im.kind == Kind::video) {
    const cv::Mat rgb(frame.height, frame.width, CV_8UC3, const_cast<std::uint8_t*>(frame.rgb.data()));
    cv::cvtColor(rgb, im.bgr, cv::COLOR_RGB2BGR);
    try {
      im.writer.write(im.bgr);
    } catch (const cv::Exception& e) {
      return Status::error("video output '" + im.output + "': " + e.what());
    }
  } else {
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%06d.png", im.frames);
    Status written = write_png((fs::path(im.output) / name).string(), frame);
    if (!written) return written;
  }
  ++im.frames;
  return Status::success();
}

Status VideoSink::close() {
  if (!impl_ || impl_->closed) return Status::success();
  impl_->closed = true;
  if (impl_->gif) return impl_->gif->close();
  if (impl_->kind == Kind::video) impl_->writer.release();
  return Status::success();
}

void VideoSink::abandon() {
  if (!impl_ || impl_->closed) return;
  impl_->closed = true;
  std::error_code ec;
  if (impl_->gif) {
    impl_->gif.reset();  // the unfinished temporary file goes with it
  } else if (impl_->kind == Kind::video) {
    impl_->writer.release();
    fs::remove(impl_->output, ec);
  }
}

VideoSink::Kind VideoSink::kind() const { return impl_->kind; }
const std::string& VideoSink::output_path() const { return impl_->output; }
const std::string& VideoSink::description() const { return impl_->description; }
int VideoSink::frames_written() const { return impl_->frames; }

}  // namespace physface
