// The tangent stiffness K = -df/dx of eq. 4's static forces, assembled into a fixed sparse
// pattern: shared by implicit Euler (M + h Gamma + h^2 K) and the static solver (K).
#include "sim/tangent_internal.h"

#include <algorithm>

#include "physface/sim/forces.h"
#include "physface/sim/sim_state.h"
#include "sim/volume_internal.h"

namespace physface {

TangentCache* build_tangent_cache(const FaceModel& model) {
  auto* c = new TangentCache;
  c->model = &model;
  c->dof_of_node.assign(model.n_nodes, -1);
  for (Index n : model.mobile_nodes) {
    c->dof_of_node[n] = c->n_dofs;
    c->n_dofs += 3;
  }
  std::vector<Eigen::Triplet<Real>> trip;
  auto block = [&](Index p, Index q) {
    const Index dp = c->dof_of_node[p], dq = c->dof_of_node[q];
    if (dp < 0 || dq < 0) return;
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) trip.emplace_back(dp + r, dq + col, 0.0);
  };
  for (Index n : model.mobile_nodes) block(n, n);
  for (Index k = 0; k < model.n_springs; ++k) {
    block(model.spring_i[k], model.spring_j[k]);
    block(model.spring_j[k], model.spring_i[k]);
  }
  for (const auto& e : model.volumes)
    for (int a = 0; a < e.n_nodes; ++a)
      for (int b = 0; b < e.n_nodes; ++b) block(e.node[a], e.node[b]);
  for (const auto& pair : model.lid_pairs) {
    block(pair[0], pair[1]);
    block(pair[1], pair[0]);
  }
  c->A.resize(c->n_dofs, c->n_dofs);
  c->A.setFromTriplets(trip.begin(), trip.end());
  c->A.makeCompressed();
  auto offset = [&](Index p, Index q) -> int {
    const Index dp = c->dof_of_node[p], dq = c->dof_of_node[q];
    if (dp < 0 || dq < 0) return -1;
    return static_cast<int>(&c->A.coeffRef(dp, dq) - c->A.valuePtr());
  };
  // the 9 entries of a block are not contiguous in column storage: store the (0,0) offset of each
  // column; rows within a column are contiguous because the block's 3 rows are consecutive dofs
  c->diag_block.assign(model.n_nodes, -1);
  for (Index n : model.mobile_nodes) c->diag_block[n] = offset(n, n);
  c->spring_block.resize(model.n_springs);
  for (Index k = 0; k < model.n_springs; ++k) {
    const Index i = model.spring_i[k], j = model.spring_j[k];
    c->spring_block[k] = {offset(i, i), offset(j, j), offset(i, j), offset(j, i)};
  }
  c->volume_block.resize(model.volumes.size());
  for (std::size_t v = 0; v < model.volumes.size(); ++v) {
    const auto& e = model.volumes[v];
    for (int a = 0; a < e.n_nodes; ++a)
      for (int b = 0; b < e.n_nodes; ++b) c->volume_block[v].push_back(offset(e.node[a], e.node[b]));
  }
  c->lid_block.resize(model.lid_pairs.size());
  for (std::size_t p = 0; p < model.lid_pairs.size(); ++p)
    c->lid_block[p] = {offset(model.lid_pairs[p][0], model.lid_pairs[p][1]), offset(model.lid_pairs[p][1], model.lid_pairs[p][0])};
  c->rhs.setZero(c->n_dofs);
  c->dv.setZero(c->n_dofs);
  return c;
}

TangentCache& tangent_cache_for(const FaceModel& model, SimScratch& scratch) {
  TangentCache* c = scratch.tangent;
  Index mobile_dofs = 3 * static_cast<Index>(model.mobile_nodes.size());
  if (!c || c->model != &model || c->n_dofs != mobile_dofs ||
      c->dof_of_node.size() != static_cast<std::size_t>(model.n_nodes)) {
    delete c;
    scratch.tangent = c = build_tangent_cache(model);
  }
  return *c;
}

void add_tangent_block(TangentCache& c, int off, const Eigen::Matrix3d& B, Real s, Index col_dof) {
  if (off < 0) return;
  Real* val = c.A.valuePtr();
  const int* outer = c.A.outerIndexPtr();
  // column col_dof holds rows r0..r0+2 contiguously at off; next columns start at their own offset
  const int col0_start = outer[col_dof];
  const int rel = off - col0_start;
  for (int col = 0; col < 3; ++col) {
    const int base = outer[col_dof + col] + rel;
    for (int r = 0; r < 3; ++r) val[base + r] += s * B(r, col);
  }
}

void add_tangent(const FaceModel& model, const Real* x, TangentCache& c, Real scale, bool exact) {
  // springs: axial slope along u, the tension / length across it (clamped at zero when compressed)
  for (Index k = 0; k < model.n_springs; ++k) {
    const Index i = model.spring_i[k], j = model.spring_j[k];
    const Vec3 r(x[3 * j] - x[3 * i], x[3 * j + 1] - x[3 * i + 1], x[3 * j + 2] - x[3 * i + 2]);
    const Real len = r.norm();
    if (len <= 0) continue;
    const Real e = len - model.spring_rest[k];
    const bool high = e > model.spring_knee[k];
    const Real slope = high ? model.spring_beta[k] : model.spring_alpha[k];
    const Real tension = biphasic_tension(e, model.spring_alpha[k], model.spring_beta[k], model.spring_knee[k],
                                          model.spring_law);
    const Vec3 u = r / len;
    const Eigen::Matrix3d uu = u * u.transpose();
    // projected: clamped at zero, since a compressed spring's transverse stiffness is negative
    const Real geo = exact ? tension / len : std::max<Real>(tension / len, 0.0);
    const Eigen::Matrix3d B = slope * uu + geo * (Eigen::Matrix3d::Identity() - uu);
    const auto& off = c.spring_block[k];
    add_tangent_block(c, off[0], B, scale, c.dof_of_node[i] >= 0 ? c.dof_of_node[i] : 0);
    add_tangent_block(c, off[1], B, scale, c.dof_of_node[j] >= 0 ? c.dof_of_node[j] : 0);
    add_tangent_block(c, off[2], B, -scale, c.dof_of_node[j] >= 0 ? c.dof_of_node[j] : 0);
    add_tangent_block(c, off[3], B, -scale, c.dof_of_node[i] >= 0 ? c.dof_of_node[i] : 0);
  }
  // volume: the Gauss-Newton part, and when exact the volume's curvature
  auto gradient = [](int n_nodes, const Vec3* p, Vec3* g) { return n_nodes == 4 ? volume::tet(p, g) : volume::prism(p, g); };
  Eigen::Matrix<Real, 18, 18> H;
  for (std::size_t v = 0; v < model.volumes.size(); ++v) {
    const auto& e = model.volumes[v];
    Vec3 p[6], g[6];
    for (int a = 0; a < e.n_nodes; ++a) p[a] = Vec3(x[3 * e.node[a]], x[3 * e.node[a] + 1], x[3 * e.node[a] + 2]);
    const Real vol = gradient(e.n_nodes, p, g);
    Eigen::Matrix<Real, 3, 6> G;
    for (int a = 0; a < e.n_nodes; ++a) G.col(a) = g[a];
    const Real w = e.stiffness / std::abs(e.rest_volume);
    if (exact) {
      // w (V - V0) d2V/dx2 by central differences of the closed-form gradient (V is a cubic in the
      // positions, its gradient a quadratic, for which central differences are exact)
      const Real err = vol - e.rest_volume;
      Real size = 0;
      for (int a = 1; a < e.n_nodes; ++a) size = std::max(size, (p[a] - p[0]).norm());
      const Real step = 1e-5 * size;
      for (int a = 0; a < e.n_nodes; ++a)
        for (int k = 0; k < 3; ++k) {
          Vec3 q[6], gp[6], gm[6];
          for (int i = 0; i < e.n_nodes; ++i) q[i] = p[i];
          q[a][k] += step;
          gradient(e.n_nodes, q, gp);
          q[a][k] -= 2 * step;
          gradient(e.n_nodes, q, gm);
          for (int b = 0; b < e.n_nodes; ++b) H.block<3, 1>(3 * b, 3 * a + k) = err * (gp[b] - gm[b]) / (2 * step);
        }
    }
    for (int a = 0; a < e.n_nodes; ++a)
      for (int b = 0; b < e.n_nodes; ++b) {
        const int off = c.volume_block[v][a * e.n_nodes + b];
        if (off < 0) continue;
        Eigen::Matrix3d B = G.col(a) * G.col(b).transpose();
        if (exact) B += 0.5 * (H.block<3, 3>(3 * a, 3 * b) + H.block<3, 3>(3 * b, 3 * a).transpose());
        add_tangent_block(c, off, B, scale * w, c.dof_of_node[e.node[b]]);
      }
  }
  // drives
  for (const DriveNode& d : model.drives)
    if (c.dof_of_node[d.node] >= 0)
      add_tangent_block(c, c.diag_block[d.node], d.stiffness * Eigen::Matrix3d::Identity(), scale, c.dof_of_node[d.node]);
  // eye contact: k along the radius; across it the push's turn, -k (R - d) / d, is negative (kept
  // only when exact)
  if (model.has_eye_contact())
    for (std::size_t k = 0; k < model.contact_nodes.size(); ++k) {
      const Index n = model.contact_nodes[k];
      if (c.dof_of_node[n] < 0) continue;
      const Eyeball& ball = model.contact_ball[model.contact_node_ball[k]];
      const Vec3 r = Vec3(x[3 * n], x[3 * n + 1], x[3 * n + 2]) - ball.centre;
      const Real d = r.norm();
      if (!(d < ball.radius) || d == 0) continue;
      const Vec3 u = r / d;
      const Eigen::Matrix3d uu = u * u.transpose();
      Eigen::Matrix3d B = model.contact_stiffness * uu;
      if (exact) B -= model.contact_stiffness * (ball.radius - d) / d * (Eigen::Matrix3d::Identity() - uu);
      add_tangent_block(c, c.diag_block[n], B, scale, c.dof_of_node[n]);
    }
  // the lids' pairs: k e e^T on each end's own block, minus it across
  if (model.has_eye_contact())
    for (std::size_t p = 0; p < model.lid_pairs.size(); ++p) {
      const Index u = model.lid_pairs[p][0], l = model.lid_pairs[p][1];
      const Vec3& e = model.lid_pair_dir[p];
      const Real g = (Vec3(x[3 * u], x[3 * u + 1], x[3 * u + 2]) - Vec3(x[3 * l], x[3 * l + 1], x[3 * l + 2])).dot(e);
      if (!(g < model.lid_gap)) continue;
      const Eigen::Matrix3d B = model.contact_stiffness * e * e.transpose();
      const Index du = c.dof_of_node[u], dl = c.dof_of_node[l];
      if (du >= 0) add_tangent_block(c, c.diag_block[u], B, scale, du);
      if (dl >= 0) add_tangent_block(c, c.diag_block[l], B, scale, dl);
      if (du >= 0 && dl >= 0) {
        add_tangent_block(c, c.lid_block[p][0], B, -scale, dl);
        add_tangent_block(c, c.lid_block[p][1], B, -scale, du);
      }
    }
}

}  // namespace physface
