#pragma once
// Batch files: the stills `physface batch` renders, one [[still]] table each (docs/cli.md).
#include <string>
#include <vector>

#include "physface/core/status.h"
#include "physface/facs/facs.h"

namespace physface {

/// One still of a batch file: its file name (without .png), its controls and its camera view.
struct BatchStill {
  std::string name;
  ControlRequest request;
  std::string view;
};

/// Reads a batch file. A still without a view gets `default_view`. Names must be file-name safe
/// (no '/', no control characters, not . or .., at most 200 bytes) and distinct. Errors name
/// file:line:column and the key. Controls and views are checked against the rig by the caller.
Status load_batch(const std::string& path, const std::string& default_view, std::vector<BatchStill>* stills);

}  // namespace physface
