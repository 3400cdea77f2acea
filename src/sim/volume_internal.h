#pragma once
// Volume of the lattice's elements and its gradient (T&W90 §3.3), shared by the force pass and the
// implicit Jacobian.
//
// A prism's side faces are quadrilaterals that bend when the tissue deforms, so "its volume"
// needs a rule. Splitting it into three tetrahedra depends on the order of its vertices, which a
// mirror image reverses: a symmetric face then feels asymmetric forces and settles lopsided. We
// use the polyhedron whose quads are fanned from their centroids instead: its volume depends on
// the shape alone. With the quad centroid m and A = sum_i p_i x p_{i+1}, a quad adds m.A / 6 and
// each triangle a.(b x c) / 6 (divergence theorem, faces oriented outward).
#include "physface/core/types.h"

namespace physface::volume {

/// Signed volume of the tetrahedron (p0, p1, p2, p3) and its gradient g (4 entries).
inline Real tet(const Vec3* p, Vec3* g) {
  const Vec3 ab = p[1] - p[0], ac = p[2] - p[0], ad = p[3] - p[0];
  g[1] = ac.cross(ad) / 6.0;
  g[2] = ad.cross(ab) / 6.0;
  g[3] = ab.cross(ac) / 6.0;
  g[0] = -(g[1] + g[2] + g[3]);
  return ab.dot(g[1]);
}

/// Signed volume of the prism with top (p0, p1, p2) and bottom (p3, p4, p5) and its gradient g
/// (6 entries). Positions are taken relative to p0 for accuracy; the result does not depend on it.
inline Real prism(const Vec3* p_in, Vec3* g) {
  Vec3 p[6];
  for (int i = 0; i < 6; ++i) {
    p[i] = p_in[i] - p_in[0];
    g[i].setZero();
  }
  Real v = 0;
  // a triangle face (a, b, c), outward: a.(b x c) / 6
  auto tri = [&](int a, int b, int c) {
    v += p[a].dot(p[b].cross(p[c])) / 6.0;
    g[a] += p[b].cross(p[c]) / 6.0;
    g[b] += p[c].cross(p[a]) / 6.0;
    g[c] += p[a].cross(p[b]) / 6.0;
  };
  // a quad face (q0..q3), outward, fanned from its centroid
  auto quad = [&](int q0, int q1, int q2, int q3) {
    const int q[4] = {q0, q1, q2, q3};
    const Vec3 m = 0.25 * (p[q0] + p[q1] + p[q2] + p[q3]);
    Vec3 A = Vec3::Zero();
    for (int i = 0; i < 4; ++i) A += p[q[i]].cross(p[q[(i + 1) % 4]]);
    v += m.dot(A) / 6.0;
    for (int i = 0; i < 4; ++i) g[q[i]] += (0.25 * A + (p[q[(i + 1) % 4]] - p[q[(i + 3) % 4]]).cross(m)) / 6.0;
  };
  tri(0, 1, 2);
  tri(3, 5, 4);
  quad(1, 0, 3, 4);
  quad(2, 1, 4, 5);
  quad(0, 2, 5, 3);
  return v;
}

}  // namespace physface::volume
