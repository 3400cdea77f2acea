// The time step: one call per integrator, each a few whole-array updates around eval_acceleration.
// Prescribed nodes (bone, jaw, lattice corners) have inverse mass 0: their acceleration is zero and
// their velocity stays zero, so every integrator leaves them where the controls put them.
#include "physface/sim/step.h"

#include <chrono>
#include <cmath>
#include <sstream>

#include "physface/sim/forces.h"
#include "sim/forces_internal.h"
#include "sim/tangent_internal.h"
#include "sim/volume_internal.h"

namespace physface {

namespace {

using Flat = Eigen::Map<Eigen::VectorXd>;
inline Flat flat(Matrix3X& m) { return Flat(m.data(), m.size()); }

void accel(const FaceModel& model, const SimState& s, const Matrix3X& x, const Matrix3X& v, SimScratch& scr,
           Matrix3X& a) {
  eval_acceleration(model, x.data(), v.data(), s.drive_target.data(), scr.f.data(), scr.springs, a.data());
}

// ---------------------------------------------------------------- implicit Euler
// One Newton iteration of backward Euler on the velocity (Baraff & Witkin 1998 form):
//   (M + h Gamma + h^2 K) dv = h (f(x) - Gamma v - h K v),  x += h (v + dv)
// K = -df/dx from springs (geometric part clamped to stay positive semi-definite), volume terms
// (Gauss-Newton part k_v/|V0| g g^T), drives and the eye contact; the system is symmetric positive
// definite. A solve that fails (CG short of its tolerance, LDLT on a matrix that is not positive)
// leaves the state as it was and marks it for the watchdog.

void implicit_euler_step(const FaceModel& model, const SimOptions& opt, SimState& s, SimScratch& scr) {
  TangentCache& c = tangent_cache_for(model, scr);
  const Real h = opt.dt;
  const Real* x = s.x.data();
  // K alone first, for K v (recovering it from the assembled system as (A v - (M + h Gamma) v) / h^2
  // cancels digits as h shrinks)
  std::fill(c.A.valuePtr(), c.A.valuePtr() + c.A.nonZeros(), 0.0);
  add_tangent(model, x, c, 1.0);
  Eigen::VectorXd& vm = c.dv;  // reuse as the mobile velocity vector
  for (Index n : model.mobile_nodes) {
    const Index d = c.dof_of_node[n];
    for (int r = 0; r < 3; ++r) vm[d + r] = s.v(r, n);
  }
  Eigen::VectorXd& kv = c.rhs;
  kv.noalias() = c.A * vm;
  // right-hand side h (f - Gamma v - h K v)
  static_forces(model, x, s.drive_target.data(), scr.f.data(), scr.springs);
  for (Index n : model.mobile_nodes) {
    const Index d = c.dof_of_node[n];
    for (int r = 0; r < 3; ++r) kv[d + r] = h * (scr.f(r, n) - model.node_damping[n] * s.v(r, n) - h * kv[d + r]);
  }
  // the system matrix: h^2 K, then mass and damping on the diagonal
  const Real h2 = h * h;
  for (Real* a = c.A.valuePtr(); a != c.A.valuePtr() + c.A.nonZeros(); ++a) *a *= h2;
  for (Index n : model.mobile_nodes) {
    const Eigen::Matrix3d D = (model.node_mass[n] + h * model.node_damping[n]) * Eigen::Matrix3d::Identity();
    add_tangent_block(c, c.diag_block[n], D, 1.0, c.dof_of_node[n]);
  }
  bool solved = false;
  if (opt.linear_solver == LinearSolver::ldlt) {
    if (!c.ldlt_analyzed) { c.ldlt.analyzePattern(c.A); c.ldlt_analyzed = true; }
    c.ldlt.factorize(c.A);
    solved = c.ldlt.info() == Eigen::Success;
    if (solved) c.dv = c.ldlt.solve(c.rhs);
    c.last_iterations = 1;
    if (!solved) s.step_failure = SimState::StepFailure::ldlt_not_positive;
  } else {
    c.cg.setTolerance(opt.cg_tolerance);
    c.cg.setMaxIterations(opt.cg_max_iterations);
    c.cg.compute(c.A);
    c.dv = c.cg.solve(c.rhs);
    c.last_iterations = static_cast<int>(c.cg.iterations());
    solved = c.cg.info() == Eigen::Success && c.dv.allFinite();
    if (!solved) s.step_failure = SimState::StepFailure::cg_no_convergence;
  }
  if (!solved) return;
  for (Index n : model.mobile_nodes) {
    const Index d = c.dof_of_node[n];
    for (int r = 0; r < 3; ++r) {
      s.v(r, n) += c.dv[d + r];
      s.x(r, n) += h * s.v(r, n);
    }
  }
}

}  // namespace

void step(const FaceModel& model, const SimOptions& opt, SimState& s, SimScratch& scr) {
  if (s.step_failure != SimState::StepFailure::none) return;  // frozen where the failed solve left it
  const Real h = opt.dt;
  scr.springs.threads = opt.threads;
  auto X = flat(s.x), V = flat(s.v);
  switch (opt.integrator) {
    case Integrator::euler: {  // eq. 5 as printed: v first, then x with the new v
      accel(model, s, s.x, s.v, scr, scr.a0);
      V += h * flat(scr.a0);
      X += h * V;
      break;
    }
    case Integrator::explicit_euler: {  // forward Euler: both from the old state
      accel(model, s, s.x, s.v, scr, scr.a0);
      X += h * V;
      V += h * flat(scr.a0);
      break;
    }
    case Integrator::symplectic_euler: {  // x with the old v, then v from the force at the new x
      X += h * V;
      accel(model, s, s.x, s.v, scr, scr.a0);
      V += h * flat(scr.a0);
      break;
    }
    case Integrator::rk2_midpoint: {
      // the paper's RK2; each phase is one fused loop over the state (measured ~4% faster)
      const Index n = 3 * model.n_nodes;
      Real* __restrict x = s.x.data();
      Real* __restrict v = s.v.data();
      Real* __restrict x1 = scr.x1.data();
      Real* __restrict v1 = scr.v1.data();
      const Real* __restrict a0 = scr.a0.data();
      const Real* __restrict a1 = scr.a1.data();
      // large models: both evaluations and the updates in one parallel region (any thread count)
      if (detail::rk2_midpoint_partitioned(model, h, x, v, s.drive_target.data(), v1, scr.springs)) break;
      // models with a SIMD layout: the updates fused into the force passes
      if (detail::rk2_midpoint_fused(model, h, x, v, s.drive_target.data(), v1, scr.springs)) break;
      // hand-built models without one: the plain phases
      accel(model, s, s.x, s.v, scr, scr.a0);
      for (Index k = 0; k < n; ++k) {
        x1[k] = x[k] + 0.5 * h * v[k];
        v1[k] = v[k] + 0.5 * h * a0[k];
      }
      accel(model, s, scr.x1, scr.v1, scr, scr.a1);
      for (Index k = 0; k < n; ++k) {
        x[k] += h * v1[k];
        v[k] += h * a1[k];
      }
      break;
    }
    case Integrator::rk2_heun: {
      accel(model, s, s.x, s.v, scr, scr.a0);
      flat(scr.x1) = X + h * V;
      flat(scr.v1) = V + h * flat(scr.a0);
      accel(model, s, scr.x1, scr.v1, scr, scr.a1);
      X += (0.5 * h) * (V + flat(scr.v1));
      V += (0.5 * h) * (flat(scr.a0) + flat(scr.a1));
      break;
    }
    case Integrator::rk4: {
      // k1..k4 for (x, v); scratch a0..a3 hold accelerations, x1/v1 the stage state. The stage
      // velocities needed for x are V, V + h/2 a0, V + h/2 a1, V + h a2.
      accel(model, s, s.x, s.v, scr, scr.a0);
      flat(scr.x1) = X + (0.5 * h) * V;
      flat(scr.v1) = V + (0.5 * h) * flat(scr.a0);
      accel(model, s, scr.x1, scr.v1, scr, scr.a1);
      flat(scr.x1) = X + (0.5 * h) * flat(scr.v1);
      flat(scr.v1) = V + (0.5 * h) * flat(scr.a1);
      accel(model, s, scr.x1, scr.v1, scr, scr.a2);
      flat(scr.x1) = X + h * flat(scr.v1);
      flat(scr.v1) = V + h * flat(scr.a2);
      accel(model, s, scr.x1, scr.v1, scr, scr.a3);
      // x gains h/6 (v1 + 2 v2 + 2 v3 + v4) = h/6 (6 v0 + h (a0 + a1 + a2))
      X += h * V + (h * h / 6.0) * (flat(scr.a0) + flat(scr.a1) + flat(scr.a2));
      V += (h / 6.0) * (flat(scr.a0) + 2.0 * flat(scr.a1) + 2.0 * flat(scr.a2) + flat(scr.a3));
      break;
    }
    case Integrator::implicit_euler: implicit_euler_step(model, opt, s, scr); break;
  }
  s.t += h;
  ++s.steps;
}

}  // namespace physface

namespace physface {

WatchdogReport check_state(const FaceModel& model, const SimOptions& opt, const WatchdogOptions& limits,
                           const SimState& s) {
  WatchdogReport r;
  if (s.step_failure != SimState::StepFailure::none) {
    r.ok = false;
    r.what = s.step_failure == SimState::StepFailure::cg_no_convergence
                 ? "implicit Euler's conjugate gradient did not reach sim.cg_tolerance " + std::to_string(opt.cg_tolerance) +
                       " within sim.cg_max_iterations = " + std::to_string(opt.cg_max_iterations) +
                       " (raise it, or set sim.linear_solver = \"ldlt\")"
                 : std::string("implicit Euler's system matrix is not positive definite (sparse LDLT failed)");
    return r;
  }
  // NaN / Inf anywhere
  for (Index n = 0; n < model.n_nodes; ++n)
    if (!s.x.col(n).allFinite() || !s.v.col(n).allFinite()) {
      r.ok = false;
      r.what = "a NaN or infinite position/velocity";
      r.worst_node = n;
      return r;
    }
  // runaway speed: a node covering a large part of the model in one step
  const Real speed_limit = limits.max_speed_factor * model.size() / opt.dt;
  Real worst_speed = 0;
  Index worst_node = -1;
  for (Index n : model.mobile_nodes) {
    const Real sp = s.v.col(n).norm();
    if (sp > worst_speed) { worst_speed = sp; worst_node = n; }
  }
  if (worst_speed > speed_limit) {
    r.ok = false;
    r.what = "runaway speed";
    r.worst_node = worst_node;
    r.worst_value = worst_speed;
    return r;
  }
  // absurd strain; very short springs (thinned columns) are judged against half the mean
  // spring length, so a millimetre of motion does not count as a thousand percent
  Real mean_rest = 0;
  for (Index k = 0; k < model.n_springs; ++k) mean_rest += model.spring_rest[k];
  mean_rest /= std::max<Index>(model.n_springs, 1);
  Real worst_strain = 0;
  Index worst_spring = -1;
  for (Index k = 0; k < model.n_springs; ++k) {
    const Real len = (s.x.col(model.spring_j[k]) - s.x.col(model.spring_i[k])).norm();
    const Real strain = std::abs(len - model.spring_rest[k]) / std::max(model.spring_rest[k], 0.5 * mean_rest);
    if (strain > worst_strain) { worst_strain = strain; worst_spring = k; }
  }
  if (worst_strain > limits.max_strain) {
    r.ok = false;
    r.what = "absurd strain";
    r.worst_spring = worst_spring;
    r.worst_value = worst_strain;
  }
  return r;
}

std::string watchdog_message(const FaceModel& model, const SimOptions& opt, const SimState& s,
                             const WatchdogReport& r) {
  std::ostringstream msg;
  msg << "scene '" << model.name << "' diverged at step " << s.steps << " (t = " << s.t << "): " << r.what;
  if (r.worst_spring >= 0) {
    const Index k = r.worst_spring;
    msg << " on " << spring_layer_name(model.spring_layer[k]) << " spring " << k << " (nodes " << model.spring_i[k] << "-"
        << model.spring_j[k] << ", strain " << r.worst_value << ")";
  } else if (r.worst_node >= 0) {
    msg << " at " << node_layer_name(model.node_layer[r.worst_node]) << " node " << r.worst_node;
    if (r.worst_value > 0) msg << " (speed " << r.worst_value << ")";
  }
  msg << " with " << integrator_name(opt.integrator) << ", dt = " << opt.dt;
  if (opt.substeps != 1)
    msg << " (sim.dt = " << opt.dt * opt.substeps << " times " << 1.0 / opt.substeps << " on the refined face)";
  msg << ". Try a smaller dt (e.g. --dt " << opt.dt * opt.substeps / 4 << "), the implicit integrator (--integrator implicit-euler), "
      << "or a lower large-strain stiffness beta";
  return msg.str();
}

Residual residual(const FaceModel& model, const SimState& s, SimScratch& scr) {
  Residual r;
  static_forces(model, s.x.data(), s.drive_target.data(), scr.f.data(), scr.springs);
  for (Index n : model.mobile_nodes) {
    const Real f = scr.f.col(n).norm(), v = s.v.col(n).norm();
    if (f > r.max_force) { r.max_force = f; r.worst_node = n; }
    r.max_speed = std::max(r.max_speed, v);
  }
  return r;
}

EquilibriumSummary run_to_equilibrium(const FaceModel& model, const SimOptions& opt, const EquilibriumOptions& eq,
                                      const WatchdogOptions& limits, SimState& s, SimScratch& scr,
                                      const EquilibriumProgress& progress) {
  EquilibriumSummary sum;
  const auto start = std::chrono::steady_clock::now();
  const std::int64_t steps0 = s.steps;
  const Real t0 = s.t;
  for (;;) {
    sum.final_residual = residual(model, s, scr);
    if (progress) progress(s, sum.final_residual);
    if (sum.final_residual.max_speed <= eq.tol_speed && sum.final_residual.max_force <= eq.tol_force) {
      sum.termination = Termination::converged;
      break;
    }
    if (s.t - t0 >= eq.max_time) {
      sum.termination = Termination::max_time;
      break;
    }
    for (int k = 0; k < eq.check_every; ++k) step(model, opt, s, scr);
    sum.watchdog = check_state(model, opt, limits, s);
    if (!sum.watchdog.ok) {
      sum.termination = Termination::diverged;
      sum.message = watchdog_message(model, opt, s, sum.watchdog);
      break;
    }
  }
  sum.steps = s.steps - steps0;
  sum.sim_time = s.t - t0;
  sum.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (sum.termination == Termination::max_time) {
    std::ostringstream msg;
    msg << "scene '" << model.name << "' did not settle within max_time = " << eq.max_time
        << " (largest speed " << sum.final_residual.max_speed << " vs tol_speed " << eq.tol_speed
        << ", largest force " << sum.final_residual.max_force << " vs tol_force " << eq.tol_force
        << "); raise max_time or loosen the tolerances";
    sum.message = msg.str();
  }
  return sum;
}

bool run_for(const FaceModel& model, const SimOptions& opt, const WatchdogOptions& limits, Real duration,
             SimState& s, SimScratch& scr, WatchdogReport* report) {
  const auto n = static_cast<std::int64_t>(std::llround(duration / opt.dt));
  for (std::int64_t k = 0; k < n; ++k) {
    step(model, opt, s, scr);
    if ((k + 1) % 10 == 0 || k + 1 == n) {
      WatchdogReport r = check_state(model, opt, limits, s);
      if (!r.ok) {
        if (report) *report = r;
        return false;
      }
    }
  }
  if (report) *report = WatchdogReport{};
  return true;
}

}  // namespace physface
