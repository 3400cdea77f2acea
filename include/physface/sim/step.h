#pragma once
// One time step of eq. 4 with the chosen integrator, and the stability watchdog.
#include <functional>
#include <string>

#include "physface/sim/sim_options.h"
#include "physface/sim/sim_state.h"

namespace physface {

/// Advances `state` by options.dt. The explicit integrators never allocate; implicit Euler builds
/// its tangent's sparse pattern on its first step (in the scratch, rebuilt for another model) and
/// its linear solver (Eigen's CG or LDLT) may allocate work space every step. A failed implicit
/// solve leaves the state unchanged with state.step_failure set, which check_state reports.
void step(const FaceModel& model, const SimOptions& options, SimState& state, SimScratch& scratch);

/// What the watchdog found. `ok` false means the state must not be used or written.
struct WatchdogReport {
  bool ok = true;
  std::string what;        // "NaN position", "absurd strain", "runaway speed"
  Index worst_node = -1;
  Index worst_spring = -1;
  Real worst_value = 0;
};

/// Checks a state for a failed implicit step, NaN/Inf, runaway speed and absurd strain.
WatchdogReport check_state(const FaceModel& model, const SimOptions& options, const WatchdogOptions& limits,
                           const SimState& state);

/// One-line message for a watchdog stop naming scene, step, time, culprit and remedies.
std::string watchdog_message(const FaceModel& model, const SimOptions& options, const SimState& state,
                             const WatchdogReport& report);

/// Largest node speed and largest residual force on a mobile node.
struct Residual {
  Real max_speed = 0;
  Real max_force = 0;
  Index worst_node = -1;
};
Residual residual(const FaceModel& model, const SimState& state, SimScratch& scratch);

enum class Termination { converged, max_time, diverged };

struct EquilibriumSummary {
  Termination termination = Termination::converged;
  std::int64_t steps = 0;
  Real sim_time = 0;
  double wall_seconds = 0;
  Residual final_residual;
  WatchdogReport watchdog;
  std::string message;  // a one-line account (failure reason when not converged)
  bool usable() const { return termination == Termination::converged; }
};

/// Called after each equilibrium check with the state and its residual (progress reports).
using EquilibriumProgress = std::function<void(const SimState&, const Residual&)>;

/// Integrates until both tolerances hold (checked every check_every steps), max_time passes, or the
/// watchdog stops it; `progress`, if set, after each check.
EquilibriumSummary run_to_equilibrium(const FaceModel& model, const SimOptions& options,
                                      const EquilibriumOptions& eq, const WatchdogOptions& limits,
                                      SimState& state, SimScratch& scratch,
                                      const EquilibriumProgress& progress = {});

/// Integrates a fixed simulated duration (with watchdog checks); false with report if it diverged.
bool run_for(const FaceModel& model, const SimOptions& options, const WatchdogOptions& limits, Real duration,
             SimState& state, SimScratch& scratch, WatchdogReport* report);

}  // namespace physface
