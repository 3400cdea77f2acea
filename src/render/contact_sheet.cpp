// Contact sheet: tiles in a grid with a caption strip under each (T&W90 Fig. 6 style).
#include "physface/render/contact_sheet.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace physface {

Image compose_contact_sheet(const std::vector<Image>& tiles, const std::vector<std::string>& captions,
                            int columns) {
  Image sheet;
  if (tiles.empty()) return sheet;
  const int n = static_cast<int>(tiles.size());
  if (columns <= 0) columns = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  columns = std::min(columns, n);
  const int rows = (n + columns - 1) / columns;

  int cell_w = 1, cell_h = 1;
  for (const Image& tile : tiles) {
    cell_w = std::max(cell_w, tile.width);
    cell_h = std::max(cell_h, tile.height);
  }
  // caption strip and padding scale with the tile size so text stays legible on large tiles
  const int pad = std::max(4, cell_w / 64);
  const double base_scale = std::max(0.4, cell_w / 640.0);
  const int thickness = std::max(1, static_cast<int>(std::lround(base_scale * 1.5)));
  int baseline = 0;
  const int text_h = cv::getTextSize("Hg", cv::FONT_HERSHEY_SIMPLEX, base_scale, thickness, &baseline).height;
  const int caption_h = text_h + baseline + 2 * pad;

  const int sheet_w = columns * cell_w + (columns + 1) * pad;
  const int sheet_h = rows * (cell_h + caption_h) + pad;
  cv::Mat canvas(sheet_h, sheet_w, CV_8UC3, cv::Scalar(255, 255, 255));

  for (int i = 0; i < n; ++i) {
    const Image& tile = tiles[i];
    const int col = i % columns, row = i / columns;
    const int x0 = pad + col * (cell_w + pad);
    const int y0 = pad + row * (cell_h + caption_h);
    if (!tile.empty() && tile.is_consistent()) {
      // tiles smaller than the cell are centred in it
      const cv::Mat source(tile.height, tile.width, CV_8UC3, const_cast<std::uint8_t*>(tile.rgb.data()));
      const int dx = (cell_w - tile.width) / 2, dy = (cell_h - tile.height) / 2;
      source.copyTo(canvas(cv::Rect(x0 + dx, y0 + dy, tile.width, tile.height)));
    }
    if (i < static_cast<int>(captions.size()) && !captions[i].empty()) {
      double scale = base_scale;
      cv::Size size = cv::getTextSize(captions[i], cv::FONT_HERSHEY_SIMPLEX, scale, thickness, &baseline);
      if (size.width > cell_w) {
        scale *= static_cast<double>(cell_w) / size.width;
        size = cv::getTextSize(captions[i], cv::FONT_HERSHEY_SIMPLEX, scale, thickness, &baseline);
      }
      const cv::Point origin(x0 + (cell_w - size.width) / 2, y0 + cell_h + pad + text_h);
      cv::putText(canvas, captions[i], origin, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), thickness,
                  cv::LINE_AA);
    }
  }

  // the canvas is filled in RGB order already (white and black are channel-symmetric)
  sheet.width = sheet_w;
  sheet.height = sheet_h;
  sheet.rgb.assign(canvas.data, canvas.data + canvas.total() * canvas.elemSize());
  return sheet;
}

}  // namespace physface
