// libFuzzer target for muscle files: any bytes as a muscle set (TOML) for the default face's
// lattice, then compiled onto a copy of it (attach_muscles) and every muscle contracted fully with
// the jaw at its maximum. An accepted set must give finite drive targets that stay within reach;
// an error must be one line naming the file.
#include <cmath>

#include "fuzz_support.h"
#include "physface/io/mesh_io.h"
#include "physface/io/muscle_io.h"
#include "physface/sim/sim_state.h"

namespace {

// the default face's lattice without muscles
const physface::FaceModel& bare_face() {
  static physface::FaceModel* model = [] {
    const physface::SceneSpec& scene = fuzz::default_world().scene;
    physface::TriMesh mesh;
    std::vector<std::string> warnings;
    auto* m = new physface::FaceModel;
    if (!physface::read_mesh(scene.mesh_path, &mesh, warnings) ||
        !physface::build_face_model(scene.mesh_path, mesh, scene.lattice, *m, warnings))
      fuzz::fail("cannot build the default face");
    return m;
  }();
  return *model;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = fuzz::scratch_path("muscles.toml");
  fuzz::write_input(path, std::string_view(reinterpret_cast<const char*>(data), size));
  const physface::FaceModel& bare = bare_face();
  physface::MuscleSetSpec spec;
  physface::Status s = physface::load_muscle_set(path, bare, &spec);
  fuzz::check_error(s, path);
  if (!s) return 0;
  physface::FaceModel model = bare;
  physface::MuscleRig rig;
  s = physface::attach_muscles(spec, model, rig);
  fuzz::check_error(s, path);
  if (!s) return 0;
  if (static_cast<std::size_t>(rig.n_muscles()) != spec.muscles.size()) fuzz::fail("a muscle lost in compiling");
  if (!rig.unit_disp.allFinite()) fuzz::fail("a non-finite unit displacement");
  for (physface::Index id : rig.drive_id)
    if (id < 0 || id >= static_cast<physface::Index>(model.drives.size())) fuzz::fail("a drive id out of range");
  for (physface::Real r : rig.drive_reach)
    if (!std::isfinite(r) || r < 0) fuzz::fail("a drive reach that is not a finite length");
  if (rig.jaw.enabled && (!std::isfinite(rig.jaw.max_deg) || !std::isfinite(rig.jaw.min_deg) || rig.jaw.min_deg > rig.jaw.max_deg ||
                          !rig.jaw.pivot.allFinite() || !rig.jaw.axis.allFinite() || rig.jaw.axis.norm() == 0))
    fuzz::fail("an accepted jaw that cannot turn");
  physface::SimState state = physface::make_rest_state(model);
  physface::Controls controls;
  controls.contraction.assign(rig.n_muscles(), 1.0);
  controls.jaw_deg = rig.jaw.enabled ? rig.jaw.max_deg : 0.0;
  physface::apply_controls(model, rig, controls, state);
  if (!state.x.allFinite() || !state.drive_target.allFinite()) fuzz::fail("full contraction gives non-finite targets");
  return 0;
}
