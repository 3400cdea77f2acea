// libFuzzer target for scene files: any bytes as a scene (TOML), with `--set` overrides taken from
// the input's lines that start with "#! " (TOML comments, so the file itself is unchanged by them).
// An accepted scene must hold what the solver relies on; an error must be one line naming the file.
#include <cmath>
#include <sstream>

#include "fuzz_support.h"
#include "physface/io/scene_io.h"

namespace {

[[noreturn]] void fail_scene(const char* what) {
  std::fprintf(stderr, "accepted scene with a bad %s\n", what);
  fuzz::fail("an accepted scene breaks what the solver relies on");
}

void check_scene(const physface::SceneSpec& s) {
  const auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(s.sim.dt)) fail_scene("dt");
  if (s.sim.substeps < 1) fail_scene("substeps");
  if (!positive(s.equilibrium.tol_force) || !positive(s.equilibrium.tol_speed)) fail_scene("tolerances");
  if (!(s.equilibrium.ramp_time >= 0) || !std::isfinite(s.equilibrium.ramp_time)) fail_scene("ramp_time");
  if (!positive(s.equilibrium.max_time) || !positive(s.equilibrium.static_tol_force)) fail_scene("max_time or static_tol_force");
  if (s.equilibrium.check_every < 1) fail_scene("check_every");
  if (s.equilibrium.load_steps < 1) fail_scene("load_steps");
  if (s.refine < 0 || s.refine > 4) fail_scene("refine");
  if (!positive(s.lattice.node_mass)) fail_scene("node_mass");
  if (s.kind == physface::SceneKind::face && s.mesh_path.empty()) fail_scene("a face scene without a mesh");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = fuzz::scratch_path("scene.toml");
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  fuzz::write_input(path, bytes);
  std::vector<std::string> overrides;
  std::istringstream lines{std::string(bytes)};
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("#! ", 0) == 0) overrides.push_back(line.substr(3));
  physface::SceneSpec scene;
  const physface::Status s = physface::load_scene(path, overrides, &scene);
  if (!s) {
    // an override's error names the option instead of the file
    if (overrides.empty()) fuzz::check_error(s, path);
    else if (s.message.empty() || s.message.find('\n') != std::string::npos) fuzz::fail("not a one-line error");
    return 0;
  }
  check_scene(scene);
  return 0;
}
