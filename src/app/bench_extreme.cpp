// Extreme cases. Each case runs with the paper's explicit RK2 and with implicit Euler from the same
// start, to equilibrium, to max_time, or to a watchdog stop; the table says which, after how many
// steps, and whether the state is finite (a stopped run's state is discarded, never written).
#include "app/bench_extreme.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "app/output_files.h"
#include "physface/app/session.h"
#include "physface/sim/forces.h"

namespace physface {

namespace fs = std::filesystem;

namespace {

std::string fmt(double v, int precision = 3) {
  std::ostringstream o;
  o << std::setprecision(precision) << v;
  return o.str();
}

struct Case {
  std::string name;
  FaceModel model;
  MuscleRig rig;
  Controls controls;
  SimState start;
  EquilibriumOptions eq;
  WatchdogOptions watchdog;
  Real ramp_time = 0;  // controls ramp in (face); 0: on from t = 0
};

struct Outcome {
  std::string integrator;
  Real dt = 0;
  EquilibriumSummary summary;
  bool finite = false;
};

Outcome run(const Case& c, Integrator integ, Real dt, Real max_time) {
  SimOptions opt;
  opt.integrator = integ;
  opt.dt = dt;
  opt.linear_solver = LinearSolver::ldlt;
  EquilibriumOptions eq = c.eq;
  eq.max_time = max_time;
  SimState s = c.start;
  SimScratch scr = make_scratch(c.model);
  Outcome o{integrator_name(integ), dt, {}, false};
  const auto t0 = std::chrono::steady_clock::now();
  auto wall = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  // the ramp (face: muscles and jaw take ramp_time to reach the controls), watched like the rest
  const auto ramp_steps = static_cast<std::int64_t>(std::ceil(c.ramp_time / dt));
  for (std::int64_t k = 1; k <= ramp_steps; ++k) {
    Controls partial = c.controls;
    const Real f = static_cast<Real>(k) / static_cast<Real>(ramp_steps);
    for (auto& x : partial.contraction) x *= f;
    partial.jaw_deg *= f;
    apply_controls(c.model, c.rig, partial, s);
    step(c.model, opt, s, scr);
    if (k % 10 == 0 || k == ramp_steps) {
      const WatchdogReport r = check_state(c.model, opt, c.watchdog, s);
      if (!r.ok) {
        o.summary.termination = Termination::diverged;
        o.summary.watchdog = r;
        o.summary.steps = s.steps;
        o.summary.sim_time = s.t;
        o.summary.message = watchdog_message(c.model, opt, s, r);
        o.summary.wall_seconds = wall();
        return o;
      }
    }
  }
  if (ramp_steps > 0) apply_controls(c.model, c.rig, c.controls, s);
  o.summary = run_to_equilibrium(c.model, opt, eq, c.watchdog, s, scr);
  o.summary.steps = s.steps;
  o.summary.sim_time = s.t;
  o.summary.wall_seconds = wall();
  o.finite = s.x.allFinite() && s.v.allFinite();
  return o;
}

// largest dt of [lo, hi] at which RK2 stays stable for T (bisection in log dt, watchdog = divergence)
Real rk2_limit(const Case& c, Real T, Real lo, Real hi, int iterations) {
  auto stable = [&](Real dt) {
    SimOptions opt;
    opt.dt = dt;
    SimState s = c.start;
    SimScratch scr = make_scratch(c.model);
    WatchdogReport r;
    return run_for(c.model, opt, c.watchdog, T, s, scr, &r);
  };
  for (int k = 0; k < iterations; ++k) {
    const Real mid = std::sqrt(lo * hi);
    (stable(mid) ? lo : hi) = mid;
  }
  return lo;
}

// the patch scene with overrides, its muscle at 0.8 from t = 0
Case patch_case(const std::string& name, const std::vector<std::string>& overrides) {
  World w;
  if (Status s = load_world("patch", overrides, &w); !s) throw UsageError{s.message};
  Case c;
  c.name = name;
  c.controls.contraction.assign(w.rig.n_muscles(), 0.0);
  if (Index k = w.rig.find("patch_muscle"); k >= 0) c.controls.contraction[k] = 0.8;
  c.start = make_rest_state(w.model);
  apply_controls(w.model, w.rig, c.controls, c.start);
  c.model = std::move(w.model);
  c.rig = std::move(w.rig);
  c.eq = w.scene.equilibrium;
  c.watchdog = w.scene.watchdog;
  return c;
}

void displace(Case& c, Real amount) {
  for (Index n : c.model.mobile_nodes)
    c.start.x.col(n) += amount * Vec3(std::sin(1.0 + n), std::cos(1.3 * n), std::sin(0.7 * n));
}

}  // namespace

std::string run_extreme_cases(const ExtremeOptions& opt) {
  std::ostringstream csv;
  csv << "case,integrator,dt,outcome,steps,sim_time,wall_s,finite_state,detail\n";
  std::ostringstream md;
  md << "## Extreme cases (each run to equilibrium, to max_time, or to a watchdog stop)\n\n"
     << "| case | integrator | dt | outcome | steps | simulated time | wall (s) | state |\n"
     << "|---|---|---:|---|---:|---:|---:|---|\n";
  const Real max_time_explicit = opt.quick ? 40 : 400;
  const Real max_time_implicit = opt.quick ? 20 : 400;
  const Real max_time_face_implicit = opt.quick ? 2 : 150;  // a CG solve per step on the face: 50-100x dearer
  std::vector<std::pair<Case, std::vector<std::pair<Integrator, Real>>>> cases;

  {  // 1. every muscle at full contraction, the jaw fully open (the default face)
    World w;
    if (Status s = load_world("face", {}, &w); !s) throw UsageError{s.message};
    Case c;
    c.name = "face: every muscle at 1.0, jaw open " + fmt(w.rig.jaw.max_deg) + " deg";
    c.controls.contraction.assign(w.rig.n_muscles(), 1.0);
    c.controls.jaw_deg = w.rig.jaw.max_deg;
    c.start = make_rest_state(w.model);
    c.ramp_time = w.scene.equilibrium.ramp_time;
    c.eq = w.scene.equilibrium;
    c.watchdog = w.scene.watchdog;
    c.model = std::move(w.model);
    c.rig = std::move(w.rig);
    cases.push_back({std::move(c), {{Integrator::rk2_midpoint, 0.02}, {Integrator::implicit_euler, 0.08}}});
  }
  {  // 2. beta/alpha = 10^4 with the knee at 5% strain (beta active under the muscle)
    std::vector<std::string> o;
    for (const char* layer : {"epidermis", "dermis", "subcutaneous", "muscle"}) {
      o.push_back(std::string("lattice.") + layer + ".alpha=0.49");
      o.push_back(std::string("lattice.") + layer + ".beta=4900.0");
      o.push_back(std::string("lattice.") + layer + ".strain_knee=0.05");
    }
    cases.push_back({patch_case("patch: beta/alpha = 1e4", o), {{Integrator::rk2_midpoint, 0.02}, {Integrator::implicit_euler, 0.02}}});
  }
  {  // 3. dt at twice RK2's measured limit
    Case c = patch_case("patch: dt at 2x the measured RK2 limit", {});
    const Real limit = rk2_limit(c, opt.quick ? 1.0 : 4.0, 1e-3, 0.5, opt.quick ? 8 : 14);
    c.name += " (" + fmt(limit) + ")";
    cases.push_back({std::move(c), {{Integrator::rk2_midpoint, 2 * limit}, {Integrator::implicit_euler, 2 * limit}}});
  }
  {  // 4. a nearly flat element: one surface edge collapsed to 0.5% of its length (sliver triangles,
     // near-zero-volume tetrahedra and prisms below them)
    World w;
    if (Status s = load_world("patch", {}, &w); !s) throw UsageError{s.message};
    const SceneSpec& sc = w.scene;
    TriMesh mesh = make_flat_patch(sc.patch_nx, sc.patch_ny, sc.patch_spacing);
    const Index v = (sc.patch_ny / 2) * sc.patch_nx + sc.patch_nx / 2, u = v + 1;
    mesh.vertices.col(v) = mesh.vertices.col(u) + 0.005 * (mesh.vertices.col(v) - mesh.vertices.col(u));
    Case c;
    c.name = "patch: nearly flat elements (an edge collapsed to 0.5%)";
    std::vector<std::string> warnings;
    if (Status s = build_face_model("degenerate patch", mesh, sc.lattice, c.model, warnings); !s) throw UsageError{s.message};
    c.model.name = "degenerate patch";
    Real smallest = 1e300, typical = 0;
    for (const VolumeElement& e : c.model.volumes) smallest = std::min(smallest, std::abs(e.rest_volume)), typical += std::abs(e.rest_volume);
    typical /= std::max<std::size_t>(c.model.volumes.size(), 1);
    c.name += ", smallest volume " + fmt(smallest / typical, 2) + " of the mean";
    c.start = make_rest_state(c.model);
    c.eq = sc.equilibrium;
    c.watchdog = sc.watchdog;
    displace(c, 0.05);
    cases.push_back({std::move(c), {{Integrator::rk2_midpoint, 0.02}, {Integrator::implicit_euler, 0.02}}});
  }
  {  // 5. masses spanning 10^4 (m0 / 100 .. m0 * 100, log-spread over the mobile nodes)
    Case c = patch_case("patch: node masses spanning 1e4", {});
    FaceModel& m = c.model;
    const auto nm = static_cast<Index>(m.mobile_nodes.size());
    for (Index q = 0; q < nm; ++q) {
      const Index n = m.mobile_nodes[q];
      const Real frac = q == 0 ? 0.0 : q == 1 ? 1.0 : std::fmod(0.6180339887 * static_cast<Real>(q), 1.0);
      m.node_mass[n] *= std::pow(10.0, 4.0 * frac - 2.0);
      m.node_inv_mass[n] = 1.0 / m.node_mass[n];
    }
    cases.push_back({std::move(c), {{Integrator::rk2_midpoint, 0.02}, {Integrator::implicit_euler, 0.02}}});
  }

  for (auto& [c, runs] : cases) {
    for (auto [integ, dt] : runs) {
      const bool face = c.model.n_nodes > 2000;
      const Outcome o = run(c, integ, dt,
                            integ != Integrator::implicit_euler ? max_time_explicit
                            : face                              ? max_time_face_implicit
                                                                : max_time_implicit);
      const EquilibriumSummary& s = o.summary;
      std::string outcome, state;
      switch (s.termination) {
        case Termination::converged: outcome = "equilibrium"; break;
        case Termination::max_time: outcome = "bounded, not settled by t = " + fmt(s.sim_time); break;
        case Termination::diverged: outcome = "watchdog stop: " + s.watchdog.what; break;
      }
      if (s.termination == Termination::diverged) state = "discarded (nothing written)";
      else state = o.finite ? "finite" : "NaN!";
      csv << "\"" << c.name << "\"," << o.integrator << "," << dt << ",\"" << outcome << "\"," << s.steps << "," << s.sim_time
          << "," << s.wall_seconds << "," << (s.termination == Termination::diverged ? "discarded" : o.finite ? "finite" : "nan")
          << ",\"" << s.message << "\"\n";
      md << "| " << c.name << " | " << o.integrator << " | " << fmt(dt) << " | " << outcome << " | " << s.steps << " | "
         << fmt(s.sim_time) << " | " << fmt(s.wall_seconds, 2) << " | " << state << " |\n";
      std::cout << "extreme: " << c.name << ", " << o.integrator << " dt " << fmt(dt) << ": " << outcome << "\n" << std::flush;
    }
  }
  md << "\n";
  write_text_file_or_throw((fs::path(opt.out_dir) / "extreme.csv").string(), csv.str());
  write_text_file_or_throw((fs::path(opt.out_dir) / "extreme.md").string(), md.str());
  return md.str();
}

}  // namespace physface
