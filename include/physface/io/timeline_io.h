#pragma once
#include <string>

#include "physface/facs/timeline.h"

namespace physface {

/// Reads an animation script (TOML; see docs/animation.md). Errors name file:line:column and key.
Status load_timeline(const std::string& path, Timeline* timeline);

}  // namespace physface
