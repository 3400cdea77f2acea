#include "physface/app/session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <ostream>
#include <sstream>

#include "physface/io/mesh_io.h"
#include "physface/io/muscle_io.h"
#include "physface/sim/forces.h"
#include "physface/sim/static_solve.h"

namespace physface {

Status load_world(const std::string& scene_name, const std::vector<std::string>& overrides, World* w) {
  const auto t0 = std::chrono::steady_clock::now();
  if (Status s = load_scene(scene_name, overrides, &w->scene); !s) return s;
  const SceneSpec& sc = w->scene;
  std::string why;
  if (!sc.sim.is_valid(&why)) return Status::error(sc.source + ": sim: " + why);
  if (!sc.equilibrium.is_valid(&why)) return Status::error(sc.source + ": equilibrium: " + why);
  // the lattice's own checks, named after the scene file that sets them
  if (sc.kind != SceneKind::lattice && !sc.lattice.is_valid(&why)) return Status::error(sc.source + ": lattice: " + why);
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
      if (!sc.lattice.fits(mesh, &why)) return Status::error(sc.source + ": lattice: " + why + "; the face: " + sc.mesh_path);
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

namespace {

// the most steps a dynamic settle may take from fraction f0 of the controls: its ramp and max_time
Real dynamic_step_bound(const World& w, Real f0) {
  const SimOptions& opt = w.scene.sim;
  return opt.steps_for(w.scene.equilibrium.ramp_time * (1 - f0)) + opt.steps_for(w.scene.equilibrium.max_time);
}

std::string step_budget_message(const World& w, Real steps) {
  std::ostringstream msg;
  msg << w.scene.source << ": equilibrium.ramp_time " << w.scene.equilibrium.ramp_time << " and max_time "
      << w.scene.equilibrium.max_time << " at a step of " << w.scene.sim.dt << " could take " << steps
      << " steps, more than sim.max_steps = " << w.scene.sim.max_steps
      << "; raise the dt, lower max_time or ramp_time, or raise sim.max_steps";
  return msg.str();
}

// Newton's polish of a static solve: far below any tolerance a user sets, above round-off
constexpr Real kPolishTolerance = 1e-10;

// the controls scaled by f (muscle contractions and the jaw angle): the load path both solvers follow
Controls scaled_controls(const Controls& full, Real f) {
  Controls partial = full;
  for (auto& c : partial.contraction) c *= f;
  partial.jaw_deg *= f;
  return partial;
}

// the dynamic path: the controls ramp from fraction f0 to 1 over (1 - f0) ramp_time (muscles take
// time to contract; an instant jump of the targets would overshoot), then the lattice settles
EquilibriumSummary settle_dynamic(const World& w, const Controls& controls, Real f0, SimState& state, SimScratch& scratch,
                                  const EquilibriumProgress& progress) {
  const SimOptions& opt = w.scene.sim;
  // the step counts in checked form: a dt of 1e-300 must not overflow them, nor 1e-9 run for hours
  // silently (a dynamic settle is refused up front; a static solve's fallback ends here, unsettled)
  if (const Real bound = dynamic_step_bound(w, f0); !(bound <= static_cast<Real>(opt.max_steps))) {
    EquilibriumSummary sum;
    sum.termination = Termination::max_time;
    sum.sim_time = state.t;
    sum.message = step_budget_message(w, bound);
    return sum;
  }
  const auto ramp_steps = static_cast<std::int64_t>(opt.steps_for(w.scene.equilibrium.ramp_time * (1 - f0)));
  const int check_every = w.scene.equilibrium.check_every;
  for (std::int64_t k = 1; k <= ramp_steps; ++k) {
    const Real f = f0 + (1 - f0) * static_cast<Real>(k) / static_cast<Real>(ramp_steps);
    apply_controls(w.model, w.rig, scaled_controls(controls, f), state);
    step(w.model, opt, state, scratch);
    // the watchdog watches the ramp too: a run can diverge before the controls are all in
    if (k % check_every == 0 || k == ramp_steps) {
      const WatchdogReport report = check_state(w.model, opt, w.scene.watchdog, state);
      if (!report.ok) {
        EquilibriumSummary sum;
        sum.termination = Termination::diverged;
        sum.steps = k;
        sum.sim_time = state.t;
        sum.watchdog = report;
        sum.message = watchdog_message(w.model, opt, state, report) + " (during the control ramp)";
        return sum;
      }
    }
  }
  apply_controls(w.model, w.rig, controls, state);
  EquilibriumSummary sum = run_to_equilibrium(w.model, opt, w.scene.equilibrium, w.scene.watchdog, state, scratch, progress);
  sum.steps += ramp_steps;
  return sum;
}

}  // namespace

Status settle(const World& w, const ControlRequest& request, SettleResult* out, const EquilibriumProgress& progress,
              const StaticProgress& static_progress) {
  if (Status s = resolve_controls(w.rig, w.facs, request, &out->controls); !s) return s;
  out->state = make_rest_state(w.model);
  SimScratch scratch = make_scratch(w.model);
  const EquilibriumOptions& eq = w.scene.equilibrium;
  out->solver = eq.solver;
  out->statics = StaticSummary{};
  out->note.clear();
  if (eq.solver == EquilibriumSolver::dynamic) {
    if (const Real bound = dynamic_step_bound(w, 0); !(bound <= static_cast<Real>(w.scene.sim.max_steps)))
      return Status::error(step_budget_message(w, bound));
    out->summary = settle_dynamic(w, out->controls, 0, out->state, scratch, progress);
    return Status::success();
  }
  // newton, lbfgs: load continuation, the controls in load_steps equal increments, each solve warm from the last,
  // so the solution follows the branch the dynamic ramp follows from rest
  const auto t0 = std::chrono::steady_clock::now();
  const bool newton = eq.solver == EquilibriumSolver::newton;
  StaticSummary& total = out->statics;
  auto add = [&](const StaticSummary& one) {
    total.iterations += one.iterations;
    total.energy_evaluations += one.energy_evaluations;
    total.shifted += one.shifted;
    total.projected += one.projected;
    total.factor_seconds += one.factor_seconds;
    total.max_force = one.max_force;
    total.worst_node = one.worst_node;
    total.stop = one.stop;
    total.message = one.message;
  };
  Real reached = 0;
  for (int k = 1; k <= eq.load_steps; ++k) {
    const bool last = k == eq.load_steps;
    const Real f = static_cast<Real>(k) / eq.load_steps;
    apply_controls(w.model, w.rig, scaled_controls(out->controls, f), out->state);
    StaticOptions so;
    // an intermediate load only starts the next one: a looser tolerance
    so.tol_force = last ? eq.static_tol_force : 100 * eq.static_tol_force;
    if (!newton) so.max_iterations = 20000;
    if (static_progress)
      so.on_iteration = [&, k](int iterations, Real max_force) { static_progress(k, eq.load_steps, iterations, max_force); };
    const StaticSummary one = newton ? solve_static(w.model, so, out->state, scratch)
                                     : solve_static_lbfgs(w.model, so, out->state, scratch);
    add(one);
    if (one.stop == StaticStop::singular)
      return Status::error("scene '" + w.scene.name + "': " + one.message);
    if (!one.converged()) {
      // the dynamic relaxation takes over from the last solved load, and says so
      out->note = "scene '" + w.scene.name + "': load step " + std::to_string(k) + "/" + std::to_string(eq.load_steps) +
                  ": " + one.message + "; fell back to dynamic relaxation";
      out->summary = settle_dynamic(w, out->controls, reached, out->state, scratch, progress);
      total.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      return Status::success();
    }
    reached = f;
  }
  if (!newton) {
    // L-BFGS ends anywhere in the tolerance ball, which on the face's soft modes is 1e-4 cm wide and
    // depends on the path (the force kernels' rounding moves it); a few Newton steps from there
    // converge quadratically to the minimum itself, so stills agree to round-off on every CPU
    const SimState before = out->state;
    StaticOptions polish;
    polish.tol_force = kPolishTolerance;
    polish.max_iterations = 8;
    const StaticSummary p = solve_static(w.model, polish, out->state, scratch);
    total.factor_seconds += p.factor_seconds;
    if (p.converged()) {
      total.polish_iterations = p.iterations;
      total.max_force = p.max_force;
      total.message = p.message;
    } else {
      out->state = before;  // the L-BFGS solution stands; it met the tolerance
    }
  }
  total.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EquilibriumSummary& sum = out->summary;
  sum = EquilibriumSummary{};
  sum.termination = Termination::converged;
  sum.wall_seconds = total.seconds;
  sum.final_residual = residual(w.model, out->state, scratch);
  sum.message = total.message;
  return Status::success();
}

std::string settle_work(const SettleResult& r) {
  if (r.solver != EquilibriumSolver::dynamic && r.note.empty())
    return std::to_string(r.statics.iterations) + " " + equilibrium_solver_name(r.solver) + " iterations";
  return std::to_string(r.summary.steps) + " steps";
}

std::string settle_account(const World& w, const SettleResult& r) {
  std::ostringstream o;
  const EquilibriumSummary& sum = r.summary;
  if (r.solver != EquilibriumSolver::dynamic && r.note.empty()) {
    o << "with " << equilibrium_solver_name(r.solver) << " in " << r.statics.iterations << " iterations (" << w.scene.equilibrium.load_steps
      << " load steps";
    if (r.statics.polish_iterations) o << ", then " << r.statics.polish_iterations << " Newton";
    o << "), wall " << std::fixed << std::setprecision(3) << r.statics.seconds << " s; residual force "
      << std::scientific << std::setprecision(2) << sum.final_residual.max_force;
    return o.str();
  }
  o << "with " << integrator_name(w.scene.sim.integrator) << " (dt " << w.scene.sim.dt << ") in " << sum.steps
    << " steps, t = " << sum.sim_time << ", wall " << std::fixed << std::setprecision(3) << sum.wall_seconds
    << " s; residual force " << std::scientific << std::setprecision(2) << sum.final_residual.max_force << ", speed "
    << sum.final_residual.max_speed;
  return o.str();
}

StaticProgress static_progress_every(double seconds, std::ostream& out, const World& w) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto last = start;
  return [=, &out, &w](int load_step, int load_steps, int iterations, Real max_force) mutable {
    const auto now = Clock::now();
    if (std::chrono::duration<double>(now - last).count() < seconds) return;
    last = now;
    out << "physface: solving scene '" << w.scene.name << "': load step " << load_step << "/" << load_steps << ", "
        << iterations << " " << equilibrium_solver_name(w.scene.equilibrium.solver) << " iterations, largest force "
        << max_force << " (tolerance " << w.scene.equilibrium.static_tol_force << "), "
        << std::lround(std::chrono::duration<double>(now - start).count()) << " s" << std::endl;
  };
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
