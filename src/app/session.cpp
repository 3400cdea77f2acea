#include "physface/app/session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ostream>
#include <sstream>

#include "physface/io/mesh_io.h"
#include "physface/io/muscle_io.h"
#include "physface/sim/forces.h"

namespace physface {

Status load_world(const std::string& scene_name, const std::vector<std::string>& overrides, World* w) {
  const auto t0 = std::chrono::steady_clock::now();
  if (Status s = load_scene(scene_name, overrides, &w->scene); !s) return s;
  const SceneSpec& sc = w->scene;
  std::string why;
  if (!sc.sim.is_valid(&why)) return Status::error(sc.source + ": sim: " + why);
  if (!sc.equilibrium.is_valid(&why)) return Status::error(sc.source + ": equilibrium: " + why);
  switch (sc.kind) {
    case SceneKind::lattice:
      if (Status s = build_box_lattice(sc.box, w->model); !s) return Status::error(sc.source + ": " + s.message);
      break;
    case SceneKind::patch: {
      const TriMesh patch = make_flat_patch(sc.patch_nx, sc.patch_ny, sc.patch_spacing);
      if (Status s = build_face_model(sc.source, patch, sc.lattice, w->model, w->warnings); !s) return s;
      break;
    }
    case SceneKind::face: {
      TriMesh mesh;
      if (Status s = read_mesh(sc.mesh_path, &mesh, w->warnings); !s) return s;
      if (sc.refine == 0) {
        if (Status s = build_face_model(sc.mesh_path, mesh, sc.lattice, w->model, w->warnings); !s) return s;
        break;
      }
      // refined: the input's lattice first, then its columns carried to the subdivided surface (see
      // subdivided_columns); the input's vertices keep their ids (landmarks and muscle files refer to them)
      FaceModel coarse;
      if (Status s = build_face_model(sc.mesh_path, mesh, sc.lattice, coarse, w->warnings); !s) return s;
      const Index n_input = mesh.n_vertices();
      for (Index r = 0; r < sc.refine; ++r) mesh = subdivide_midpoint(mesh);
      mesh = reorder_for_locality(mesh, n_input);
      const LatticeColumns columns = subdivided_columns(coarse, mesh, sc.lattice);
      const LatticeSpec fine = refined_lattice_spec(sc.lattice, static_cast<int>(sc.refine));
      if (Status s = build_face_model(sc.mesh_path, mesh, fine, w->model, w->warnings, &columns); !s) return s;
      // the stiffer skin and volume terms lower the explicit limit: measured on happiness (ramp +
      // 20 time units, bisection) 0.0355 / 0.0115 / 0.0031 at refine 0 / 1 / 2, so a quarter per level
      w->scene.sim.substeps = 1 << (2 * sc.refine);
      w->scene.sim.dt /= w->scene.sim.substeps;
      break;
    }
  }
  w->model.name = sc.name;
  if (!sc.muscles_path.empty()) {
    MuscleSetSpec spec;
    if (Status s = load_muscle_set(sc.muscles_path, w->model, &spec); !s) return s;
    if (Status s = attach_muscles(spec, w->model, w->rig); !s) return s;
  }
  if (!sc.facs_path.empty()) {
    if (Status s = load_facs_table(sc.facs_path, w->rig, &w->facs); !s) return s;
  }
  w->build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return Status::success();
}

Status settle(const World& w, const ControlRequest& request, SettleResult* out, const EquilibriumProgress& progress) {
  if (Status s = resolve_controls(w.rig, w.facs, request, &out->controls); !s) return s;
  out->state = make_rest_state(w.model);
  SimScratch scratch = make_scratch(w.model);
  // the controls ramp in over ramp_time (muscles take time to contract; an instant jump of the
  // targets would overshoot), then the lattice settles under the full controls
  const SimOptions& opt = w.scene.sim;
  const Real ramp = w.scene.equilibrium.ramp_time;
  const auto ramp_steps = static_cast<std::int64_t>(std::ceil(ramp / opt.dt));
  for (std::int64_t k = 1; k <= ramp_steps; ++k) {
    const Real f = static_cast<Real>(k) / static_cast<Real>(ramp_steps);
    Controls partial = out->controls;
    for (auto& c : partial.contraction) c *= f;
    partial.jaw_deg *= f;
    apply_controls(w.model, w.rig, partial, out->state);
    step(w.model, opt, out->state, scratch);
  }
  apply_controls(w.model, w.rig, out->controls, out->state);
  out->summary = run_to_equilibrium(w.model, opt, w.scene.equilibrium, w.scene.watchdog, out->state, scratch, progress);
  out->summary.steps += ramp_steps;
  return Status::success();
}

EquilibriumProgress progress_every(double seconds, std::ostream& out, const World& w) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto last = start;
  return [=, &out, &w](const SimState& s, const Residual& r) mutable {
    const auto now = Clock::now();
    if (std::chrono::duration<double>(now - last).count() < seconds) return;
    last = now;
    const EquilibriumOptions& eq = w.scene.equilibrium;
    out << "physface: settling scene '" << w.scene.name << "': t = " << s.t << " (max_time " << eq.max_time
        << "), largest speed " << r.max_speed << " (tol_speed " << eq.tol_speed << "), largest force " << r.max_force
        << " (tol_force " << eq.tol_force << "), " << s.steps << " steps in "
        << std::lround(std::chrono::duration<double>(now - start).count()) << " s" << std::endl;
  };
}

Matrix3X surface_positions(const FaceModel& model, const SimState& state) {
  return state.x.leftCols(model.n_surface);
}

Index first_inverted_element(const FaceModel& model, const SimState& state) {
  for (std::size_t e = 0; e < model.volumes.size(); ++e) {
    const VolumeElement& el = model.volumes[e];
    const Real v = element_volume(el, state.x.data());
    if (v * el.rest_volume <= 0) return static_cast<Index>(e);
  }
  return -1;
}

std::string describe_element(const FaceModel& model, Index element) {
  std::ostringstream out;
  out << "volume element " << element;
  if (element < 0 || element >= static_cast<Index>(model.volumes.size())) return out.str();
  const VolumeElement& el = model.volumes[static_cast<std::size_t>(element)];
  // the surface vertices whose columns hold the element's nodes, so a user can find it on the mesh
  std::vector<Index> vertices;
  for (int a = 0; a < el.n_nodes; ++a) {
    const Index n = el.node[static_cast<std::size_t>(a)];
    for (Index v = 0; v < model.n_surface; ++v)
      if ((n == v || model.vertex_fascia[v] == n || model.vertex_bone[v] == n) &&
          std::find(vertices.begin(), vertices.end(), v) == vertices.end())
        vertices.push_back(v);
  }
  out << " (" << spring_layer_name(static_cast<SpringLayer>(el.layer)) << (el.n_nodes == 4 ? " tetrahedron" : " prism");
  if (!vertices.empty()) {
    out << " under surface vertices";
    for (std::size_t k = 0; k < vertices.size(); ++k) out << (k ? ", " : " ") << vertices[k];
  }
  out << ")";
  return out.str();
}

}  // namespace physface
