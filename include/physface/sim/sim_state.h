#pragma once
// The plain, copyable simulation state and the scratch buffers that let a step allocate nothing.
#include <cstdint>

#include "physface/core/types.h"
#include "physface/model/face_model.h"
#include "physface/sim/forces.h"

namespace physface {

struct SimState {
  Real t = 0;                 // simulated time
  std::int64_t steps = 0;     // steps taken
  Matrix3X x;                 // (3 x n_nodes) positions; prescribed nodes are set by the controls
  Matrix3X v;                 // (3 x n_nodes) velocities; zero on prescribed nodes
  Matrix3X drive_target;      // (3 x n_drives) where each muscle-driven fascia node is pulled
  // an implicit step whose linear solve failed leaves x and v as they were and says so here; the
  // watchdog (check_state) then stops the run
  enum class StepFailure : std::uint8_t { none, cg_no_convergence, ldlt_not_positive } step_failure = StepFailure::none;
};

/// The rest state: x = rest, v = 0, drive targets at rest.
SimState make_rest_state(const FaceModel& model);

/// Stage buffers for the integrators (sized once; reused every step).
struct SimScratch {
  Matrix3X f;            // force accumulator
  Matrix3X a0, a1, a2, a3;
  Matrix3X x1, v1;       // intermediate stage state
  ForceBuffers springs;  // per-spring force vectors of the fast spring pass
  // implicit Euler and the static solver: the tangent's mobile-DOF map, pattern and factorisation
  struct TangentCache* tangent = nullptr;
  SimScratch() = default;
  SimScratch(const SimScratch&) = delete;
  SimScratch& operator=(const SimScratch&) = delete;
  SimScratch(SimScratch&&) noexcept;
  SimScratch& operator=(SimScratch&&) noexcept;
  ~SimScratch();
};

SimScratch make_scratch(const FaceModel& model);

}  // namespace physface
