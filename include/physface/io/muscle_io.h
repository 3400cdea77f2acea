#pragma once
// Muscle sets (assets/muscles/*.toml) and FACS tables (assets/facs/*.toml). Reference: docs/muscles.md.
#include <string>

#include "physface/facs/facs.h"
#include "physface/muscle/muscles.h"

namespace physface {

/// Reads a muscle set; vertex references are resolved against `model` (its surface and bone nodes).
Status load_muscle_set(const std::string& path, const FaceModel& model, MuscleSetSpec* spec);

/// Reads an action-unit / expression table; muscle names are resolved against `rig`.
Status load_facs_table(const std::string& path, const MuscleRig& rig, FacsTable* table);

}  // namespace physface
