#pragma once
// An 8-bit RGB image in memory: the renderer's output and the unit the image/video writers take.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace physface {

/// Top-down RGB8 image: row 0 is the top of the picture, pixels are packed R, G, B.
struct Image {
  int width = 0;                  // pixels
  int height = 0;                 // pixels
  std::vector<std::uint8_t> rgb;  // (height * width * 3) bytes, row-major, top row first

  bool empty() const { return width <= 0 || height <= 0; }
  /// True when the buffer holds exactly width * height pixels.
  bool is_consistent() const {
    return width >= 0 && height >= 0 &&
           rgb.size() == static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3;
  }
  /// Pointer to the R byte of pixel (x, y); x to the right, y down. No bounds check.
  std::uint8_t* pixel(int x, int y) { return rgb.data() + (static_cast<std::size_t>(y) * width + x) * 3; }
  const std::uint8_t* pixel(int x, int y) const {
    return rgb.data() + (static_cast<std::size_t>(y) * width + x) * 3;
  }
};

}  // namespace physface
