// Force terms of T&W90 eq. 4, written for speed.
//
// Rationale: springs are structure-of-arrays (i, j, rest, alpha, beta, knee) so the loop streams
// linearly through memory; positions and forces are flat xyz-interleaved double arrays (Eigen
// Matrix3X storage). Each spring's force is accumulated straight into both end nodes; the scatter
// is the price of one pass and still beats a two-pass gather on this size (measured in
// docs/benchmarks.md). Terms a scene does not have (volume, drives, gravity) are skipped entirely.
#include "physface/sim/forces.h"
#include "sim/volume_internal.h"

#include <algorithm>
#include <cmath>

namespace physface {

namespace {

inline Vec3 at(const Real* x, Index n) { return Vec3(x[3 * n], x[3 * n + 1], x[3 * n + 2]); }
inline void add_at(Real* f, Index n, const Vec3& v) {
  f[3 * n] += v.x();
  f[3 * n + 1] += v.y();
  f[3 * n + 2] += v.z();
}


}  // namespace

void add_spring_forces(const FaceModel& model, const Real* __restrict x, Real* __restrict f) {
  const Index n = model.n_springs;
  const Index* __restrict si = model.spring_i.data();
  const Index* __restrict sj = model.spring_j.data();
  const Real* __restrict rest = model.spring_rest.data();
  const Real* __restrict alpha = model.spring_alpha.data();
  const Real* __restrict beta = model.spring_beta.data();
  const Real* __restrict knee = model.spring_knee.data();
  const bool paper = model.spring_law == SpringLaw::paper;
  for (Index k = 0; k < n; ++k) {
    const Index i = 3 * si[k], j = 3 * sj[k];
    const Real dx = x[j] - x[i], dy = x[j + 1] - x[i + 1], dz = x[j + 2] - x[i + 2];
    const Real len = std::sqrt(dx * dx + dy * dy + dz * dz);
    const Real e = len - rest[k];
    // eq. 3: alpha below the knee, beta above it (continuous or as printed)
    const Real over = e - knee[k];
    const Real tension = over <= 0 ? alpha[k] * e : (paper ? beta[k] * e : alpha[k] * knee[k] + beta[k] * over);
    // eq. 1: s_k = c_k e_k r_k / |r_k|; pulls i toward j when stretched
    const Real s = len > 0 ? tension / len : 0.0;
    const Real fx = s * dx, fy = s * dy, fz = s * dz;
    f[i] += fx;
    f[i + 1] += fy;
    f[i + 2] += fz;
    f[j] -= fx;
    f[j + 1] -= fy;
    f[j + 2] -= fz;
  }
}

ForceBuffers make_force_buffers(const FaceModel& model) {
  ForceBuffers b;
  b.fx.assign(model.n_springs, 0.0);
  b.fy.assign(model.n_springs, 0.0);
  b.fz.assign(model.n_springs, 0.0);
  return b;
}

namespace {

// pass 1: branch-free so that g++ turns it into gathers + packed sqrt/div
__attribute__((target_clones("arch=x86-64-v3", "default")))
void spring_force_vectors(Index n, const Index* __restrict si, const Index* __restrict sj, const Real* __restrict rest,
                          const Real* __restrict alpha, const Real* __restrict beta, const Real* __restrict knee,
                          bool paper, const Real* __restrict x, Real* __restrict fx, Real* __restrict fy,
                          Real* __restrict fz) {
  // paper law: beta * e = beta * (over + knee); continuous: alpha * knee + beta * over
  const Real p = paper ? 1.0 : 0.0;
  for (Index k = 0; k < n; ++k) {
    const Index i = 3 * si[k], j = 3 * sj[k];
    const Real dx = x[j] - x[i], dy = x[j + 1] - x[i + 1], dz = x[j + 2] - x[i + 2];
    const Real len = std::sqrt(dx * dx + dy * dy + dz * dz);
    const Real e = len - rest[k];
    const Real over = e - knee[k];
    const Real low = alpha[k] * e;
    const Real high = (1.0 - p) * alpha[k] * knee[k] + beta[k] * (over + p * knee[k]);
    const Real tension = over <= 0 ? low : high;
    // coincident ends have dx = dy = dz = 0, so the huge quotient still gives a zero force
    const Real s = tension / std::max(len, Real(1e-300));
    fx[k] = s * dx;
    fy[k] = s * dy;
    fz[k] = s * dz;
  }
}

}  // namespace

void add_spring_forces_fast(const FaceModel& model, const Real* __restrict x, Real* __restrict f, ForceBuffers& b) {
  const Index n = model.n_springs;
  spring_force_vectors(n, model.spring_i.data(), model.spring_j.data(), model.spring_rest.data(),
                       model.spring_alpha.data(), model.spring_beta.data(), model.spring_knee.data(),
                       model.spring_law == SpringLaw::paper, x, b.fx.data(), b.fy.data(), b.fz.data());
  // pass 2: scatter
  const Index* __restrict si = model.spring_i.data();
  const Index* __restrict sj = model.spring_j.data();
  for (Index k = 0; k < n; ++k) {
    const Index i = 3 * si[k], j = 3 * sj[k];
    f[i] += b.fx[k];
    f[i + 1] += b.fy[k];
    f[i + 2] += b.fz[k];
    f[j] -= b.fx[k];
    f[j + 1] -= b.fy[k];
    f[j + 2] -= b.fz[k];
  }
}

Real element_volume(const VolumeElement& e, const Real* x) {
  Vec3 p[6], g[6];
  for (int a = 0; a < e.n_nodes; ++a) p[a] = at(x, e.node[a]);
  return e.n_nodes == 4 ? volume::tet(p, g) : volume::prism(p, g);
}

void add_volume_forces(const FaceModel& model, const Real* x, Real* f) {
  for (const VolumeElement& e : model.volumes) {
    // E = k_v (V - V0)^2 / (2 |V0|)  =>  q_i = k_v (V - V0) / |V0| * dV/dx_i, applied as -q_i
    Vec3 p[6], g[6];
    for (int a = 0; a < e.n_nodes; ++a) p[a] = at(x, e.node[a]);
    const Real v = e.n_nodes == 4 ? volume::tet(p, g) : volume::prism(p, g);
    const Real s = -e.stiffness * (v - e.rest_volume) / std::abs(e.rest_volume);
    for (int a = 0; a < e.n_nodes; ++a) add_at(f, e.node[a], s * g[a]);
  }
}

void add_drive_forces(const FaceModel& model, const Real* x, const Real* target, Real* f) {
  const Index n = static_cast<Index>(model.drives.size());
  for (Index d = 0; d < n; ++d) {
    const DriveNode& dn = model.drives[d];
    const Index i = 3 * dn.node;
    f[i] += dn.stiffness * (target[3 * d] - x[i]);
    f[i + 1] += dn.stiffness * (target[3 * d + 1] - x[i + 1]);
    f[i + 2] += dn.stiffness * (target[3 * d + 2] - x[i + 2]);
  }
}

void static_forces(const FaceModel& model, const Real* x, const Real* drive_target, Real* f, ForceBuffers& buffers) {
  const Index n3 = 3 * model.n_nodes;
  if (model.has_gravity) {
    for (Index n = 0; n < model.n_nodes; ++n) {
      const Real m = model.node_mass[n];
      f[3 * n] = m * model.gravity.x();
      f[3 * n + 1] = m * model.gravity.y();
      f[3 * n + 2] = m * model.gravity.z();
    }
  } else {
    for (Index k = 0; k < n3; ++k) f[k] = 0;
  }
  add_spring_forces_fast(model, x, f, buffers);
  if (model.has_volume()) add_volume_forces(model, x, f);
  if (model.has_drives()) add_drive_forces(model, x, drive_target, f);
}

void eval_acceleration(const FaceModel& model, const Real* x, const Real* v, const Real* drive_target, Real* f,
                       ForceBuffers& buffers, Real* a) {
  static_forces(model, x, drive_target, f, buffers);
  // a_i = (f_i - gamma_i v_i) / m_i; fixed nodes have inv_mass 0 and stay still
  const Real* __restrict inv_m = model.node_inv_mass.data();
  const Real* __restrict gamma = model.node_damping.data();
  for (Index n = 0; n < model.n_nodes; ++n) {
    const Real w = inv_m[n], g = gamma[n];
    a[3 * n] = w * (f[3 * n] - g * v[3 * n]);
    a[3 * n + 1] = w * (f[3 * n + 1] - g * v[3 * n + 1]);
    a[3 * n + 2] = w * (f[3 * n + 2] - g * v[3 * n + 2]);
  }
}

Real potential_energy(const FaceModel& model, const Real* x, const Real* drive_target) {
  Real energy = 0;
  for (Index k = 0; k < model.n_springs; ++k) {
    const Real len = (at(x, model.spring_j[k]) - at(x, model.spring_i[k])).norm();
    const Real e = len - model.spring_rest[k], knee = model.spring_knee[k];
    const Real a = model.spring_alpha[k], b = model.spring_beta[k];
    if (e <= knee) energy += 0.5 * a * e * e;
    else if (model.spring_law == SpringLaw::paper) energy += 0.5 * a * knee * knee + 0.5 * b * (e * e - knee * knee);
    else energy += 0.5 * a * knee * knee + a * knee * (e - knee) + 0.5 * b * (e - knee) * (e - knee);
  }
  for (const VolumeElement& e : model.volumes) {
    const Real dv = element_volume(e, x) - e.rest_volume;
    energy += 0.5 * e.stiffness * dv * dv / std::abs(e.rest_volume);
  }
  for (std::size_t d = 0; d < model.drives.size(); ++d)
    energy += 0.5 * model.drives[d].stiffness * (at(x, model.drives[d].node) - at(drive_target, static_cast<Index>(d))).squaredNorm();
  if (model.has_gravity)
    for (Index n = 0; n < model.n_nodes; ++n) energy -= model.node_mass[n] * model.gravity.dot(at(x, n));
  return energy;
}

Real kinetic_energy(const FaceModel& model, const Real* v) {
  Real e = 0;
  for (Index n = 0; n < model.n_nodes; ++n) e += 0.5 * model.node_mass[n] * at(v, n).squaredNorm();
  return e;
}

}  // namespace physface
