#include "plain_reference.h"

#include <cmath>

namespace physface {

ReferenceRk2::ReferenceRk2(const FaceModel& m) {
  nodes_.resize(m.n_nodes);
  for (Index n = 0; n < m.n_nodes; ++n) {
    Node& nd = nodes_[n];
    for (int k = 0; k < 3; ++k) {
      nd.x[k] = m.node_rest(k, n) + (m.node_inv_mass[n] > 0 ? 0.01 * std::sin(n + k) : 0.0);
      nd.v[k] = nd.f[k] = 0;
    }
    nd.inv_m = m.node_inv_mass[n];
    nd.gamma = m.node_damping[n];
  }
  for (Index k = 0; k < m.n_springs; ++k)
    springs_.push_back({m.spring_i[k], m.spring_j[k], m.spring_rest[k], m.spring_alpha[k], m.spring_beta[k], m.spring_knee[k]});
  mid_ = nodes_;
}

ReferenceRk2::ReferenceRk2(const FaceModel& m, const Matrix3X& x0) : ReferenceRk2(m) {
  for (Index n = 0; n < m.n_nodes; ++n)
    for (int k = 0; k < 3; ++k) nodes_[n].x[k] = x0(k, n);
  mid_ = nodes_;
}

Matrix3X ReferenceRk2::positions() const {
  Matrix3X x(3, static_cast<Index>(nodes_.size()));
  for (std::size_t n = 0; n < nodes_.size(); ++n)
    for (int k = 0; k < 3; ++k) x(k, static_cast<Index>(n)) = nodes_[n].x[k];
  return x;
}

void ReferenceRk2::forces(const std::vector<Node>& nodes) {
  for (auto& n : nodes_) n.f[0] = n.f[1] = n.f[2] = 0;
  for (const Spring& s : springs_) {
    const Node &a = nodes[s.i], &b = nodes[s.j];
    double d[3], len2 = 0;
    for (int k = 0; k < 3; ++k) { d[k] = b.x[k] - a.x[k]; len2 += d[k] * d[k]; }
    const double len = std::sqrt(len2), e = len - s.rest;
    const double t = e <= s.knee ? s.alpha * e : s.alpha * s.knee + s.beta * (e - s.knee);
    for (int k = 0; k < 3; ++k) {
      nodes_[s.i].f[k] += t * d[k] / len;
      nodes_[s.j].f[k] -= t * d[k] / len;
    }
  }
}

void ReferenceRk2::step(double dt) {
  // midpoint: forces at the current state, then at the half step
  forces(nodes_);
  for (std::size_t n = 0; n < nodes_.size(); ++n)
    for (int k = 0; k < 3; ++k) {
      const Node& nd = nodes_[n];
      mid_[n].x[k] = nd.x[k] + 0.5 * dt * nd.v[k];
      mid_[n].v[k] = nd.v[k] + 0.5 * dt * nd.inv_m * (nd.f[k] - nd.gamma * nd.v[k]);
    }
  forces(mid_);
  for (std::size_t n = 0; n < nodes_.size(); ++n)
    for (int k = 0; k < 3; ++k) {
      Node& nd = nodes_[n];
      nd.x[k] += dt * mid_[n].v[k];
      nd.v[k] += dt * nd.inv_m * (nd.f[k] - nd.gamma * mid_[n].v[k]);
    }
}

double ReferenceRk2::checksum() const {
  double s = 0;
  for (const auto& n : nodes_) s += n.x[0] + n.x[1] + n.x[2];
  return s;
}

}  // namespace physface
