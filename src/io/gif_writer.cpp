#include "gif_writer_internal.h"

#include <gif_lib.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "physface/io/temporary_file.h"

namespace physface::gif_internal {

namespace fs = std::filesystem;

namespace {

GifFileType* file_of(void* p) { return static_cast<GifFileType*>(p); }

std::string gif_error(int code) {
  const char* text = GifErrorString(code);
  return text ? text : "giflib error " + std::to_string(code);
}

}  // namespace

std::unique_ptr<GifStream> GifStream::open(const std::string& path, int width, int height, double fps, Status* status) {
  auto fail = [&](const std::string& why) {
    if (status) *status = Status::error("cannot open GIF output '" + path + "': " + why);
    return std::unique_ptr<GifStream>();
  };
  if (width <= 0 || height <= 0 || width > 65535 || height > 65535) return fail("frame size out of GIF's range");
  std::unique_ptr<GifStream> g(new GifStream);
  g->path_ = path;
  g->tmp_ = temporary_sibling(path, ".gif");
  g->width_ = width;
  g->height_ = height;
  g->fps_ = fps;
  // opened here with the usual 0666 & ~umask (giflib's own open makes it 0600)
  const int fd = ::open(g->tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
  if (fd < 0) return fail(std::strerror(errno));
  int error = 0;
  GifFileType* f = EGifOpenFileHandle(fd, &error);
  if (!f) {
    ::close(fd);
    std::error_code ec;
    fs::remove(g->tmp_, ec);
    return fail(gif_error(error));
  }
  g->gif_ = f;
  EGifSetGifVersion(f, true);
  // no global palette: every frame brings its own
  if (EGifPutScreenDesc(f, width, height, 8, 0, nullptr) == GIF_ERROR) return fail(gif_error(f->Error));
  // NETSCAPE2.0: loop for ever
  const unsigned char loop[3] = {1, 0, 0};
  if (EGifPutExtensionLeader(f, APPLICATION_EXT_FUNC_CODE) == GIF_ERROR ||
      EGifPutExtensionBlock(f, 11, "NETSCAPE2.0") == GIF_ERROR || EGifPutExtensionBlock(f, 3, loop) == GIF_ERROR ||
      EGifPutExtensionTrailer(f) == GIF_ERROR)
    return fail(gif_error(f->Error));
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  g->r_.resize(n);
  g->g_.resize(n);
  g->b_.resize(n);
  g->index_.resize(n);
  if (status) *status = Status::success();
  return g;
}

GifStream::~GifStream() {
  if (gif_) {
    int ignored = 0;
    EGifCloseFile(file_of(gif_), &ignored);
    gif_ = nullptr;
    std::error_code ec;
    fs::remove(tmp_, ec);
  }
}

Status GifStream::write(const Image& frame) {
  const std::string what = "GIF output '" + path_ + "': ";
  if (!gif_) return Status::error(what + "is closed");
  if (frame.width != width_ || frame.height != height_ || !frame.is_consistent())
    return Status::error(what + "frame of the wrong size");
  GifFileType* f = file_of(gif_);
  const std::size_t n = r_.size();
  for (std::size_t i = 0; i < n; ++i) {
    r_[i] = frame.rgb[3 * i];
    g_[i] = frame.rgb[3 * i + 1];
    b_[i] = frame.rgb[3 * i + 2];
  }
  GifColorType palette[256];
  int colours = 256;
  if (GifQuantizeBuffer(static_cast<unsigned>(width_), static_cast<unsigned>(height_), &colours, r_.data(), g_.data(),
                        b_.data(), index_.data(), palette) == GIF_ERROR)
    return Status::error(what + "colour quantisation failed");
  ColorMapObject* map = GifMakeMapObject(256, palette);
  if (!map) return Status::error(what + "out of memory");
  // delays in 1/100 s from the frame times, so rounding does not accumulate: at 30 frames/s 3, 3, 4, ...
  const auto at = [&](int k) { return static_cast<int>(std::lround(100.0 * k / fps_)); };
  GraphicsControlBlock gcb{};
  gcb.DisposalMode = DISPOSE_DO_NOT;
  gcb.UserInputFlag = false;
  gcb.DelayTime = std::max(1, at(frames_ + 1) - at(frames_));
  gcb.TransparentColor = NO_TRANSPARENT_COLOR;
  GifByteType extension[4];
  const std::size_t length = EGifGCBToExtension(&gcb, extension);
  bool ok = EGifPutExtension(f, GRAPHICS_EXT_FUNC_CODE, static_cast<int>(length), extension) != GIF_ERROR &&
            EGifPutImageDesc(f, 0, 0, width_, height_, false, map) != GIF_ERROR;
  for (int y = 0; ok && y < height_; ++y)
    ok = EGifPutLine(f, index_.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width_), width_) != GIF_ERROR;
  GifFreeMapObject(map);
  if (!ok) return Status::error(what + gif_error(f->Error));
  ++frames_;
  return Status::success();
}

Status GifStream::close() {
  if (!gif_) return Status::success();
  int error = 0;
  const int result = EGifCloseFile(file_of(gif_), &error);
  gif_ = nullptr;
  std::error_code ec;
  if (result == GIF_ERROR) {
    fs::remove(tmp_, ec);
    return Status::error("GIF output '" + path_ + "': " + gif_error(error));
  }
  fs::rename(tmp_, path_, ec);
  if (ec) {
    fs::remove(tmp_, ec);
    return Status::error("GIF output '" + path_ + "': cannot be moved into place");
  }
  return Status::success();
}

}  // namespace physface::gif_internal
