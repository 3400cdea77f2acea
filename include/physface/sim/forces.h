#pragma once
// Force terms of eq. 4. Each adds into `f` (3 x n_nodes); none allocates.
#include "physface/core/types.h"
#include "physface/model/face_model.h"

namespace physface {

/// Biphasic spring force magnitude along the spring for deformation e = |r| - l (eq. 1, 3).
/// Positive pulls the two ends together.
inline Real biphasic_tension(Real e, Real alpha, Real beta, Real knee, SpringLaw law) {
  if (e <= knee) return alpha * e;
  return law == SpringLaw::paper ? beta * e : alpha * knee + beta * (e - knee);
}

/// Work buffers of the fast force paths (sized once by make_force_buffers; no step allocates).
/// Positions and forces are held as AoS4 (x, y, z, 0 per node, 32-byte aligned) plus one sink node,
/// the layout the SIMD kernels in forces.cpp gather from and scatter into (see ForceLayout).
struct ForceBuffers {
  AlignedVector<Real> x4;  // 4 * (n_nodes + n_sinks) positions copied from x
  AlignedVector<Real> f4;  // 4 * (n_nodes + n_sinks) force accumulator; all zero between calls
  AlignedVector<Real> f4_second;  // partitioned models: the second half's accumulator (same size; zero)
  // partitioned models with drives: the drives (indices into FaceModel::drives) on each half's nodes
  std::vector<std::uint32_t> half_drives[2];
  // per layout (the whole one, or each part) with offset runs: its positions window and its two
  // force accumulators (ForceLayout::run_buffer_size; zero between calls but for positions)
  std::vector<AlignedVector<Real>> run_soa;
  // OpenMP threads for models with a partitioned layout (ForceLayout::parts; smaller models always
  // run on one); step() sets it from SimOptions::threads. The result does not depend on it.
  int threads = 1;
};
ForceBuffers make_force_buffers(const FaceModel& model);

/// The instruction set the SIMD force kernels run on in this process: "avx512", "avx2" or
/// "scalar" (the best this CPU has, chosen once at run time), for reports.
const char* force_kernel_isa();

/// g_i of eq. 2: sums every spring's force into f (restoring, so f = -g). One plain pass.
void add_spring_forces(const FaceModel& model, const Real* x, Real* f);

/// The same sum with the SIMD kernels (AVX-512 or AVX2, chosen once at run time, with a portable
/// scalar fallback) over model.force_layout. Identical results to add_spring_forces up to rounding
/// (a different summation order); deterministic. Falls back to the plain pass without a layout.
void add_spring_forces_fast(const FaceModel& model, const Real* x, Real* f, ForceBuffers& buffers);

/// -q_i: volume-restoration forces from E = k_v (V - V0)^2 / (2 |V0|) per element (§3.3).
/// The plain reference loop.
void add_volume_forces(const FaceModel& model, const Real* x, Real* f);

/// The same forces with the SIMD kernels over model.force_layout (closed-form prism gradient);
/// identical up to rounding, deterministic. Falls back to add_volume_forces without a layout.
void add_volume_forces_fast(const FaceModel& model, const Real* x, Real* f, ForceBuffers& buffers);

/// Muscle drive forces f_i = k_d (target - x) on driven fascia nodes (eq. 6 via eq. 4's f_i).
void add_drive_forces(const FaceModel& model, const Real* x, const Real* drive_target, Real* f);

/// The lids' contact with the eyeballs: a contact node inside its ball's contact radius R, at
/// distance d from the centre, is pushed out along the radius by k (R - d) (FaceModel::contact_nodes),
/// and the lid margins' pairs are held lid_gap apart (FaceModel::lid_pairs).
void add_contact_forces(const FaceModel& model, const Real* x, Real* f);
/// Its energy, the sum of k (R - d)^2 / 2 over the nodes in contact and k (gap - g)^2 / 2 over the pairs.
Real contact_energy(const FaceModel& model, const Real* x);

/// Signed volume of a tetrahedron (a, b, c, d).
inline Real tet_volume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return (b - a).dot((c - a).cross(d - a)) / 6.0;
}

/// Signed volume of a volume element at positions x.
Real element_volume(const VolumeElement& element, const Real* x);

/// Total static force (springs, volume, drives, eye contact, gravity; no damping) into f, zeroed first.
void static_forces(const FaceModel& model, const Real* x, const Real* drive_target, Real* f, ForceBuffers& buffers);

/// Acceleration a = M^-1 (f_static - gamma v) for every node (0 on fixed nodes); a zeroed first.
void eval_acceleration(const FaceModel& model, const Real* x, const Real* v, const Real* drive_target,
                       Real* f_scratch, ForceBuffers& buffers, Real* a);

/// Elastic potential energy (springs + volume + drives + eye contact - gravity work), for energy tests.
Real potential_energy(const FaceModel& model, const Real* x, const Real* drive_target);
Real kinetic_energy(const FaceModel& model, const Real* v);

}  // namespace physface
