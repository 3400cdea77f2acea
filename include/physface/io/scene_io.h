#pragma once
// Scene files (TOML): which lattice to build, its parameters, the integrator and tolerances, and
// which muscle / FACS files to load. Reference: docs/scenes.md.
#include <string>
#include <vector>

#include "physface/core/status.h"
#include "physface/model/face_model.h"
#include "physface/sim/sim_options.h"

namespace physface {

enum class SceneKind { face, patch, lattice };

struct SceneSpec {
  std::string name;            // [scene].name, used in messages
  std::string source;          // the file it came from
  SceneKind kind = SceneKind::face;
  std::string mesh_path;       // face: surface mesh (resolved relative to the scene file)
  Index refine = 0;            // face: midpoint subdivisions applied before building
  Index patch_nx = 11, patch_ny = 9;
  Real patch_spacing = 1.0;
  LatticeSpec lattice;         // face and patch
  BoxLatticeSpec box;          // lattice
  SimOptions sim;
  EquilibriumOptions equilibrium;
  WatchdogOptions watchdog;
  std::string muscles_path;    // optional muscle set (resolved)
  std::string facs_path;       // optional FACS table (resolved)
};

/// Names of the built-in scenes (assets/scenes/<name>.toml).
std::vector<std::string> builtin_scene_names();

/// Loads a scene by built-in name or path, then applies `overrides` ("section.key=value", TOML
/// values) before validation. Errors name file:line:column and the key.
Status load_scene(const std::string& name_or_path, const std::vector<std::string>& overrides, SceneSpec* scene);

}  // namespace physface
