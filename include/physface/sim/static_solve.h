#pragma once
// The static equilibrium of eq. 4 (f(x) = 0, no inertia, no damping), two ways. Newton-Raphson on
// the potential energy: the exact tangent stiffness of every term where it is positive definite
// (quadratic convergence near the minimum), the per-term projected one where it is not, a sparse
// Cholesky factorisation (CHOLMOD) whose symbolic analysis is done once per model, and a
// backtracking line search on the energy. Or L-BFGS with a diagonal stiffness preconditioner (no
// factorisation). Warm-starts from the state's positions, with the controls already
// applied (drive targets and prescribed nodes); load continuation over the controls is the caller's
// (session.cpp), because the controls live above the simulation core.
#include <functional>
#include <string>
#include <vector>

#include "physface/sim/sim_state.h"

namespace physface {

struct StaticOptions {
  // called after every iteration with its number and the largest residual force (progress reports)
  std::function<void(int iteration, Real max_force)> on_iteration;
  Real tol_force = 1e-6;     // converged when the largest residual force on a mobile node is below this
  int max_iterations = 60;   // Newton iterations
  int max_line_search = 40;  // halvings of a step before the solve stops as stalled
  Real armijo = 1e-4;        // sufficient decrease of the energy along the step
};

enum class StaticStop { converged, max_iterations, stalled, singular };

/// Ceres-style account of a solve.
struct StaticSummary {
  StaticStop stop = StaticStop::converged;
  int iterations = 0;          // Newton or L-BFGS steps taken
  int polish_iterations = 0;   // settle: Newton steps that polished an L-BFGS solution
  int energy_evaluations = 0;  // line-search evaluations
  int projected = 0;           // iterations whose exact tangent was indefinite (the projected one used)
  int shifted = 0;             // factorisations of the projected tangent that needed a diagonal shift
  Real initial_max_force = 0;
  Real max_force = 0;          // largest residual on a mobile node at the end
  Index worst_node = -1;
  double seconds = 0;
  double factor_seconds = 0;   // assembly + numeric factorisation + solves
  std::string message;         // one line: why it stopped
  std::vector<Real> history;   // newton: the largest residual force after each iteration
  bool converged() const { return stop == StaticStop::converged; }
};

const char* static_stop_name(StaticStop stop);

/// Moves the mobile nodes of `state` to the equilibrium under its drive targets and prescribed
/// nodes; velocities are zeroed. Allocates only on the first call for a model (the pattern and
/// the symbolic factorisation are cached in scratch.tangent).
StaticSummary solve_static(const FaceModel& model, const StaticOptions& options, SimState& state, SimScratch& scratch);

/// The same equilibrium by preconditioned L-BFGS (no factorisation; one force evaluation per trial).
StaticSummary solve_static_lbfgs(const FaceModel& model, const StaticOptions& options, SimState& state, SimScratch& scratch);

}  // namespace physface
