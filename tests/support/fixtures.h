#pragma once
// Small models built inline for tests: one spring, one tetrahedron, one prism, a tiny lattice.
#include "physface/model/face_model.h"
#include "physface/sim/sim_state.h"

#include <stdexcept>

namespace physface::test {

/// A model from explicit nodes (fixed where inv_mass 0) and springs, no surface.
inline FaceModel make_model(const std::vector<Vec3>& nodes, const std::vector<bool>& fixed,
                            const std::vector<std::pair<Index, Index>>& springs, const LayerParams& p,
                            Real mass = 1.0, Real damping = 0.0, Vec3 gravity = Vec3::Zero()) {
  FaceModel m;
  m.name = "test";
  m.n_nodes = static_cast<Index>(nodes.size());
  m.node_rest.resize(3, m.n_nodes);
  for (Index i = 0; i < m.n_nodes; ++i) {
    m.node_rest.col(i) = nodes[i];
    m.node_mass.push_back(mass);
    m.node_inv_mass.push_back(fixed[i] ? 0.0 : 1.0 / mass);
    m.node_damping.push_back(damping);
    m.node_layer.push_back(NodeLayer::lattice);
    if (!fixed[i]) m.mobile_nodes.push_back(i);
  }
  for (auto [i, j] : springs) {
    const Real rest = (nodes[i] - nodes[j]).norm();
    m.spring_i.push_back(i);
    m.spring_j.push_back(j);
    m.spring_rest.push_back(rest);
    m.spring_alpha.push_back(p.alpha);
    m.spring_beta.push_back(p.beta);
    m.spring_knee.push_back(p.strain_knee * rest);
    m.spring_layer.push_back(SpringLayer::lattice);
  }
  m.n_springs = static_cast<Index>(m.spring_i.size());
  m.gravity = gravity;
  m.has_gravity = gravity.squaredNorm() > 0;
  m.n_surface = 0;
  return m;
}

/// A box lattice of springs only (hexahedra with cross-struts, bottom layer fixed; alpha 2,
/// beta 20, strain knee 0.05, no volume terms): offset runs (and fans and plain lists where a
/// test edits it), no cells.
inline FaceModel spring_box(Index nx, Index ny, Index nz) {
  BoxLatticeSpec spec;
  spec.nx = nx, spec.ny = ny, spec.nz = nz;
  spec.fixed = "bottom";
  spec.springs = {2.0, 20.0, 0.05, 0.0};
  FaceModel m;
  const Status s = build_box_lattice(spec, m);
  if (!s.ok) throw std::runtime_error(s.message);
  return m;
}

}  // namespace physface::test
