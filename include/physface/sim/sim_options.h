#pragma once
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "physface/core/types.h"

namespace physface {

/// Time integrators. `euler` is eq. 5 exactly as printed (velocity first, then position with the
/// new velocity: the semi-implicit Euler-Cromer form); `explicit_euler` is the fully explicit
/// forward Euler; `symplectic_euler` is the other symplectic order (position with the old velocity,
/// then velocity from the force at the new position); `rk2_midpoint` and `rk2_heun` are the
/// paper's two-evaluation second-order Runge-Kutta; `rk4` is the classical reference;
/// `implicit_euler` is one linearised backward-Euler (Newton) step for stiff tissue.
enum class Integrator {
  euler,
  explicit_euler,
  symplectic_euler,
  rk2_midpoint,
  rk2_heun,
  rk4,
  implicit_euler,
};

const char* integrator_name(Integrator integrator);
/// Parses a name ("rk2" is rk2_midpoint); false if unknown.
bool parse_integrator(const std::string& name, Integrator* out);
std::vector<std::string> integrator_names();
/// Force evaluations per step (for ns-per-spring figures).
int force_evaluations_per_step(Integrator integrator);

enum class LinearSolver { cg, ldlt };

struct SimOptions {
  Integrator integrator = Integrator::rk2_midpoint;
  Real dt = 0.02;                  // paper: 0.02
  // steps per step of the scene's sim.dt (4^refine on a refined face, dt = sim.dt / substeps):
  // frame counts and the --dt a message suggests are in the scene's steps
  int substeps = 1;
  LinearSolver linear_solver = LinearSolver::cg;  // implicit Euler only
  Real cg_tolerance = 1e-8;
  int cg_max_iterations = 200;
  // threads for the force evaluation and the RK2 updates of models with at least
  // ForceLayout::kParallelMinSprings springs (smaller ones run on one); results are bit-identical
  // for any count. 1..kMaxThreads.
  int threads = 1;
  static constexpr int kMaxThreads = 64;
  // the step budget: a run whose dt implies more steps (a dynamic settle's ramp plus max_time, an
  // animation's duration) is refused before any work; 10^7 is 200 s at refine 4's dt with room
  std::int64_t max_steps = 10'000'000;

  bool is_valid(std::string* why) const;
  /// Steps of dt that `seconds` of simulated time take, as a real number (no overflow for any dt).
  Real steps_for(Real seconds) const { return std::ceil(seconds / dt); }
};

/// How a still reaches its equilibrium: `lbfgs` (named "static", the default) and `newton` solve
/// f(x) = 0 directly (static_solve.h) under load continuation; `dynamic` is the paper's relaxation,
/// integrating eq. 4 until it rests.
enum class EquilibriumSolver { lbfgs, newton, dynamic };
const char* equilibrium_solver_name(EquilibriumSolver solver);

/// When a state counts as settled (T&W90 §5.2: "dynamic equilibrium").
struct EquilibriumOptions {
  EquilibriumSolver solver = EquilibriumSolver::lbfgs;
  int load_steps = 4;           // static, newton: the controls arrive in this many equal increments
  Real static_tol_force = 1e-6; // static, newton: the largest residual force at the solution
  Real tol_speed = 2e-3;     // largest node speed (length / time)
  Real tol_force = 5e-4;     // largest residual (non-damping) force on a mobile node
  Real max_time = 400.0;     // give up after this much simulated time
  int check_every = 10;      // steps between convergence / watchdog checks
  Real ramp_time = 0.5;      // dynamic: controls ramp in linearly over this time before settling

  bool is_valid(std::string* why) const;
};

/// Limits of the stability watchdog.
struct WatchdogOptions {
  Real max_strain = 8.0;     // |e| / l beyond which a spring is absurdly deformed (extreme expressions reach ~5)
  Real max_speed_factor = 0.5;  // a node moving more than this fraction of the model size per step
};

}  // namespace physface
