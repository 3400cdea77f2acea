#include <gtest/gtest.h>

#include "physface/render/contact_sheet.h"

namespace physface {
namespace {

Image solid(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  Image image;
  image.width = w;
  image.height = h;
  for (int i = 0; i < w * h; ++i) image.rgb.insert(image.rgb.end(), {r, g, b});
  return image;
}

TEST(ContactSheet, LaysOutAThreeByThreeGridWithCaptions) {
  std::vector<Image> tiles;
  std::vector<std::string> captions;
  for (int i = 0; i < 9; ++i) {
    tiles.push_back(solid(64, 48, static_cast<std::uint8_t>(20 * i), 100, 200));
    captions.push_back("expression " + std::to_string(i));
  }
  const Image sheet = compose_contact_sheet(tiles, captions, 3);
  ASSERT_TRUE(sheet.is_consistent());
  EXPECT_GT(sheet.width, 3 * 64);
  EXPECT_GT(sheet.height, 3 * 48 + 3 * 10);  // room for three caption strips
  EXPECT_LT(sheet.width, 3 * 64 + 40);

  // every tile's colour appears, in row-major order (tile i in row i / 3, column i % 3: each later
  // tile below the previous one's row or to its right in the same row), and red channels keep their
  // RGB order
  int found = 0, last_x = -1, last_y = -1;
  for (int i = 0; i < 9; ++i) {
    int first_x = -1, first_y = -1;  // the tile's top-left pixel
    for (int y = 0; y < sheet.height && first_y < 0; ++y)
      for (int x = 0; x < sheet.width; ++x) {
        const std::uint8_t* p = sheet.pixel(x, y);
        if (p[0] == 20 * i && p[1] == 100 && p[2] == 200) {
          first_x = x, first_y = y;
          break;
        }
      }
    if (first_y < 0) continue;
    ++found;
    if (i % 3 == 0) {
      EXPECT_GT(first_y, last_y) << "tile " << i << " starts a new row";
    } else {
      EXPECT_EQ(first_y, last_y) << "tile " << i << " is in its row";
      EXPECT_GT(first_x, last_x) << "tile " << i << " is right of the previous";
    }
    last_x = first_x, last_y = first_y;
  }
  EXPECT_EQ(found, 9);

  // caption text: dark pixels in the strip under the first tile
  int dark = 0;
  for (int y = 0; y < sheet.height; ++y)
    for (int x = 0; x < 64; ++x) {
      const std::uint8_t* p = sheet.pixel(x, y);
      dark += p[0] < 80 && p[1] < 80 && p[2] < 80;
    }
  EXPECT_GT(dark, 10);
}

TEST(ContactSheet, PicksAGridWhenColumnsIsZeroAndHandlesNoTiles) {
  const std::vector<Image> tiles(4, solid(32, 32, 1, 2, 3));
  const Image sheet = compose_contact_sheet(tiles, {}, 0);
  EXPECT_GT(sheet.width, 2 * 32);
  EXPECT_LT(sheet.width, 3 * 32);
  EXPECT_TRUE(compose_contact_sheet({}, {}, 3).empty());
}

}  // namespace
}  // namespace physface
