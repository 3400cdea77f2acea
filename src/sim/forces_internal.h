#pragma once
#include "physface/sim/forces.h"

// Test hooks for the force kernels (private to src/sim and the tests): which instruction-set path
// the fast force functions use, and a way to run every path on one machine.

namespace physface::detail {

enum class ForceIsa { scalar = 0, avx2 = 1, avx512 = 2 };

/// The best path this CPU (and OS) supports; the fast force functions use it unless overridden.
ForceIsa best_force_isa();
/// The path in use.
ForceIsa active_force_isa();
/// Selects a path (clamped to what the CPU supports); returns the one now active. Not thread-safe
/// against concurrent force evaluations: for tests and benchmarks.
ForceIsa set_force_isa(ForceIsa isa);
const char* force_isa_name(ForceIsa isa);

/// One RK2 midpoint step of a model with a whole (not partitioned) layout, the updates fused into
/// the two force evaluations' output passes: the midpoint positions go straight into the AoS4
/// input buffer and no acceleration is stored (v1: 3 x n_nodes scratch). The same arithmetic as
/// the unfused step. False (nothing done) for other models.
bool rk2_midpoint_fused(const FaceModel& model, Real h, Real* x, Real* v, const Real* drive_target, Real* v1,
                        ForceBuffers& buffers);

/// The same for a model with a partitioned layout (ForceLayout::parts) on buffers.threads
/// threads: both force evaluations and the fused updates in one parallel region. False (nothing
/// done) for other models.
bool rk2_midpoint_partitioned(const FaceModel& model, Real h, Real* x, Real* v, const Real* drive_target, Real* v1,
                              ForceBuffers& buffers);

}  // namespace physface::detail
