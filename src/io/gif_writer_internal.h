#pragma once
// Animated GIF out, through giflib (Debian's libgif-dev): each frame quantised to its own 256-colour
// palette (median cut), looping, with delays that keep the clip's total time at the frame rate
// (GIF counts in hundredths of a second). Written to a temporary sibling, renamed on close().
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "physface/core/status.h"
#include "physface/render/image.h"

namespace physface::gif_internal {

class GifStream {
 public:
  static std::unique_ptr<GifStream> open(const std::string& path, int width, int height, double fps, Status* status);
  ~GifStream();  // an unfinished file is removed
  GifStream(const GifStream&) = delete;
  GifStream& operator=(const GifStream&) = delete;
  Status write(const Image& frame);
  /// Writes the trailer and moves the file into place.
  Status close();

 private:
  GifStream() = default;
  void* gif_ = nullptr;  // GifFileType
  std::string path_;
  std::filesystem::path tmp_;
  int width_ = 0, height_ = 0, frames_ = 0;
  double fps_ = 25;
  std::vector<unsigned char> r_, g_, b_, index_;
};

}  // namespace physface::gif_internal
