#pragma once
// Everything a command needs to simulate one scene: the scene spec, the built model, the compiled
// muscles and the FACS table. Built once per process.
#include <iosfwd>
#include <string>
#include <vector>

#include "physface/facs/facs.h"
#include "physface/io/scene_io.h"
#include "physface/model/face_model.h"
#include "physface/muscle/muscles.h"
#include "physface/sim/static_solve.h"
#include "physface/sim/step.h"

namespace physface {

struct World {
  SceneSpec scene;
  FaceModel model;
  MuscleRig rig;
  FacsTable facs;
  std::vector<std::string> warnings;
  double build_seconds = 0;
  bool verbose = false;  // print repair warnings (info, --verbose)
};

/// Loads the scene, reads its mesh, builds the lattice, attaches muscles and FACS.
Status load_world(const std::string& scene, const std::vector<std::string>& overrides, World* world);

/// Resolves the request and settles the model under it from the rest state, with the scene's
/// equilibrium.solver: static (L-BFGS, the default) or newton, each under load continuation (falls
/// back to the dynamic relaxation if a load step does not converge, and says so in `note`), or
/// dynamic (the paper's RK2 relaxation).
struct SettleResult {
  Controls controls;
  SimState state;
  EquilibriumSummary summary;       // usable() when settled; for a static solve, steps = 0
  EquilibriumSolver solver = EquilibriumSolver::lbfgs;
  StaticSummary statics;            // the static solve's account over all load steps
  std::string note;                 // a fallback to report on stderr, else empty
};
/// Called during a static solve: the load step (1..n of n), the iterations of this step so far and
/// the largest residual force.
using StaticProgress = std::function<void(int load_step, int load_steps, int iterations, Real max_force)>;

Status settle(const World& world, const ControlRequest& request, SettleResult* result,
              const EquilibriumProgress& progress = {}, const StaticProgress& static_progress = {});

/// "with static in 1073 iterations (4 load steps), wall 0.32 s; residual force
/// 3.1e-07", or the dynamic relaxation's steps, simulated time and residual: for a command's report.
std::string settle_account(const World& world, const SettleResult& result);

/// The work a settle took: "1405 steps" (dynamic) or "1073 static iterations".
std::string settle_work(const SettleResult& result);

/// A progress report for long settles (refined faces take minutes): one line on `out` whenever
/// `seconds` of wall time have passed since the last, with the simulated time, the residual
/// against the tolerances and the steps so far.
EquilibriumProgress progress_every(double seconds, std::ostream& out, const World& world);

/// The static solve's progress line, every `seconds` of wall time: "physface: solving scene 'face':
/// load step 2/4, 3000 static iterations, largest force 1.2e-04 (tolerance 1e-06), 20 s".
StaticProgress static_progress_every(double seconds, std::ostream& out, const World& world);

/// The epidermis positions of a state (3 x n_surface), in the input mesh's vertex order.
Matrix3X surface_positions(const FaceModel& model, const SimState& state);

/// Any inverted volume element in the state (index, or -1): never written out silently.
Index first_inverted_element(const FaceModel& model, const SimState& state);

/// "volume element 829 (subcutaneous prism under surface vertices 61, 76)": where an element
/// sits on the mesh, for error messages.
std::string describe_element(const FaceModel& model, Index element);

}  // namespace physface
