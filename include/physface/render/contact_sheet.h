#pragma once
// A grid of rendered frames with a caption under each, like the expression grid of T&W90 Fig. 6.
#include <string>
#include <vector>

#include "physface/render/image.h"

namespace physface {

/// Lays `tiles` out row by row in `columns` columns (<= 0 picks a near-square grid), each in a
/// cell as large as the largest tile, with captions[i] (if given) centred under tile i in black
/// on a white sheet; long captions are shrunk to fit. No tiles gives an empty image.
Image compose_contact_sheet(const std::vector<Image>& tiles, const std::vector<std::string>& captions,
                            int columns);

}  // namespace physface
