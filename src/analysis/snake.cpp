// Deformable contours, T&W90 §6.2 eq. 8-13.
//
// Rationale
// - One node array for all contours of a frame, as in the paper: contours are blocks of the
//   pentadiagonal matrix, and a break (a_i = b_i = b_{i+1} = 0) inside a contour splits a block.
// - Eq. 13 puts the linear rigidity B on the left and the nonlinear, compression-only tension and
//   the image force on the right, so M = (gamma/dt) I + B never changes while gamma/dt, b and the
//   layout stay put. M is symmetric positive definite (B = sum_k b_k d_k d_k^T with d_k the
//   second-difference stencil at node k), so it gets a sparse LDL^T (Eigen::SimplicialLDLT in
//   natural order: an open contour's pentadiagonal block has no fill, a closed contour's cyclic
//   corner entries fill only its last two rows). L and 1/D are copied into plain arrays and each
//   step does its own O(n) substitutions with x and y interleaved, as the node array stores them
//   (perf on the speed test: ~14 us per solve of 1,100 nodes against ~45 us for Eigen's solve on
//   an n x 2 right-hand side).
// - The factorisation lives in the SnakeSet (shared_ptr, so a copied set reuses it) together with
//   the values it was built from; evolve_snake compares them (O(n)) and refactors only on change,
//   so a video sequence factors once.
// - The KWT model (skimage's active_contour) puts tension on the left too and replaces the end rows
//   of open contours with non-symmetric stencils; it uses a sparse LU instead. It exists to compare
//   against skimage's published reference cases, so it copies skimage's quirks (doubled free-end
//   forces, the tanh step cap, the 10-iterate convergence test) rather than fixing them.
// - Fixed end nodes of the T&W model are eliminated symmetrically (row and column replaced by the
//   identity, their coupling moved to the right-hand side), which keeps M symmetric.
#include "physface/analysis/snake.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <Eigen/SparseLU>

namespace physface {

namespace {
using SparseMatrix = Eigen::SparseMatrix<Real>;
using Triplet = Eigen::Triplet<Real>;

bool fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

bool same_layout(const std::vector<SnakeContour>& a, const std::vector<SnakeContour>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (a[k].begin != b[k].begin || a[k].size != b[k].size || a[k].closed != b[k].closed ||
        a[k].fixed_begin != b[k].fixed_begin || a[k].fixed_end != b[k].fixed_end)
      return false;
  }
  return true;
}

// node index of contour position k (wraps for closed contours)
inline Index node_at(const SnakeContour& c, Index k) {
  if (c.closed) k = ((k % c.size) + c.size) % c.size;
  return c.begin + k;
}

inline Index n_springs(const SnakeContour& c) { return c.closed ? c.size : std::max<Index>(c.size - 1, 0); }

// contour positions k that carry a curvature term d_k (eq. 10): all for closed, interior for open
inline Index first_bend(const SnakeContour& c) { return c.closed ? 0 : 1; }
inline Index end_bend(const SnakeContour& c) { return c.closed ? c.size : c.size - 1; }

// sum_k b_k d_k d_k^T (eq. 10 as a matrix); with_tension adds sum_i a_i u_i u_i^T, u_i = e_{i+1} - e_i
void add_stiffness(const SnakeSet& set, bool with_tension, std::vector<Triplet>* t) {
  for (const SnakeContour& c : set.contours) {
    if (c.size >= 3) {
      for (Index k = first_bend(c); k < end_bend(c); ++k) {
        const Real bk = set.b[node_at(c, k)];
        if (bk == 0) continue;
        const Index idx[3] = {node_at(c, k - 1), node_at(c, k), node_at(c, k + 1)};
        const Real w[3] = {1.0, -2.0, 1.0};
        for (int r = 0; r < 3; ++r)
          for (int s = 0; s < 3; ++s) t->emplace_back(idx[r], idx[s], bk * w[r] * w[s]);
      }
    }
    if (!with_tension) continue;
    for (Index k = 0; k < n_springs(c); ++k) {
      const Index i = node_at(c, k), j = node_at(c, k + 1);
      const Real ak = set.a[i];
      if (ak == 0) continue;
      t->emplace_back(i, i, ak);
      t->emplace_back(j, j, ak);
      t->emplace_back(i, j, -ak);
      t->emplace_back(j, i, -ak);
    }
  }
}

// skimage's replaced rows for the ends of open contours (KWT model)
void kwt_end_rows(const SnakeSet& set, std::vector<Triplet>* t) {
  std::vector<char> replaced(set.n_nodes(), 0);
  std::vector<Triplet> rows;
  auto put = [&](Index row, Index first_col, std::initializer_list<Real> w) {
    replaced[row] = 1;
    Index col = first_col;
    for (Real v : w) rows.emplace_back(row, col++, v);
  };
  for (const SnakeContour& c : set.contours) {
    if (c.closed) continue;
    const Index b0 = c.begin, e1 = c.begin + c.size - 1;
    if (c.fixed_begin) {
      put(b0, b0, {});
      put(b0 + 1, b0, {1, -2, 1});
    } else {
      put(b0, b0, {1, -2, 1});
      put(b0 + 1, b0, {-1, 3, -3, 1});
    }
    if (c.fixed_end) {
      put(e1, e1, {});
      put(e1 - 1, e1 - 2, {1, -2, 1});
    } else {
      put(e1, e1 - 2, {1, -2, 1});
      put(e1 - 1, e1 - 3, {-1, 3, -3, 1});
    }
  }
  t->erase(std::remove_if(t->begin(), t->end(), [&](const Triplet& e) { return replaced[e.row()] != 0; }),
           t->end());
  t->insert(t->end(), rows.begin(), rows.end());
}

std::vector<char> fixed_nodes(const SnakeSet& set) {
  std::vector<char> fixed(set.n_nodes(), 0);
  for (const SnakeContour& c : set.contours) {
    if (c.closed || c.size == 0) continue;
    if (c.fixed_begin) fixed[c.begin] = 1;
    if (c.fixed_end) fixed[c.begin + c.size - 1] = 1;
  }
  return fixed;
}

}  // namespace

// the factored matrix of eq. 13 and the values it was built from
struct SnakeSolverCache {
  SnakeModel model{};
  Real gamma_over_dt = 0;
  std::vector<SnakeContour> contours;
  Eigen::VectorXd b;
  Eigen::VectorXd a;  // KWT only (tension is in the matrix there)
  Eigen::VectorXd anchor_stiffness;

  std::vector<char> fixed;            // per node
  std::vector<Triplet> fixed_coupling;  // T&W: (free row j, fixed node k, M_jk) moved to the rhs

  // T&W: M = L D L^T in natural order (a pentadiagonal block has no fill; a closed contour's corner
  // entries fill only its last two rows), unit L strictly below the diagonal in CSC form
  std::vector<int> l_col;   // n + 1 column starts
  std::vector<int> l_row;
  std::vector<Real> l_val;
  std::vector<Real> inv_d;
  // KWT: the non-symmetric matrix
  Eigen::SparseLU<SparseMatrix, Eigen::COLAMDOrdering<int>> lu;

  // solves M z = b in place for both axes at once; b is 2 x n like the node array
  void ldlt_solve(Matrix2X* b) const {
    Real* z = b->data();
    const int n = static_cast<int>(inv_d.size());
    for (int j = 0; j < n; ++j) {
      const Real zx = z[2 * j], zy = z[2 * j + 1];
      for (int p = l_col[j]; p < l_col[j + 1]; ++p) {
        z[2 * l_row[p]] -= l_val[p] * zx;
        z[2 * l_row[p] + 1] -= l_val[p] * zy;
      }
    }
    for (int j = 0; j < n; ++j) {
      z[2 * j] *= inv_d[j];
      z[2 * j + 1] *= inv_d[j];
    }
    for (int j = n - 1; j >= 0; --j) {
      Real zx = z[2 * j], zy = z[2 * j + 1];
      for (int p = l_col[j]; p < l_col[j + 1]; ++p) {
        zx -= l_val[p] * z[2 * l_row[p]];
        zy -= l_val[p] * z[2 * l_row[p] + 1];
      }
      z[2 * j] = zx;
      z[2 * j + 1] = zy;
    }
  }

  bool matches(const SnakeSet& set, const SnakeOptions& o) const {
    if (model != o.model || gamma_over_dt != o.gamma_over_dt || !same_layout(contours, set.contours)) return false;
    if (b.size() != set.b.size() || b != set.b) return false;
    if (anchor_stiffness.size() != set.anchor_stiffness.size() || anchor_stiffness != set.anchor_stiffness) return false;
    if (model == SnakeModel::kass_witkin_terzopoulos && (a.size() != set.a.size() || a != set.a)) return false;
    return true;
  }
};

namespace {

// builds and factors the left-hand side of eq. 13 (or of the KWT scheme); false on failure
bool factor(const SnakeSet& set, const SnakeOptions& o, SnakeSolverCache* cache, std::string* why) {
  const Index n = set.n_nodes();
  const bool kwt = o.model == SnakeModel::kass_witkin_terzopoulos;
  cache->model = o.model;
  cache->gamma_over_dt = o.gamma_over_dt;
  cache->contours = set.contours;
  cache->b = set.b;
  cache->a = kwt ? set.a : Eigen::VectorXd();
  cache->anchor_stiffness = set.anchor_stiffness;
  cache->fixed = fixed_nodes(set);
  cache->fixed_coupling.clear();

  std::vector<Triplet> t;
  t.reserve(static_cast<std::size_t>(n) * 13);
  add_stiffness(set, kwt, &t);
  if (kwt) kwt_end_rows(set, &t);
  for (Index i = 0; i < n; ++i) t.emplace_back(i, i, o.gamma_over_dt + set.anchor_stiffness[i]);

  if (!kwt) {
    // symmetric elimination of fixed nodes
    std::vector<Triplet> kept;
    kept.reserve(t.size());
    for (const Triplet& e : t) {
      const bool fr = cache->fixed[e.row()] != 0, fc = cache->fixed[e.col()] != 0;
      if (!fr && !fc) kept.push_back(e);
      else if (!fr && fc) cache->fixed_coupling.push_back(e);
    }
    for (Index i = 0; i < n; ++i)
      if (cache->fixed[i]) kept.emplace_back(i, i, 1.0);
    t.swap(kept);
  }

  SparseMatrix m(n, n);
  m.setFromTriplets(t.begin(), t.end());
  m.makeCompressed();
  if (kwt) {
    cache->lu.analyzePattern(m);
    cache->lu.factorize(m);
    if (cache->lu.info() != Eigen::Success) return fail(why, "evolve_snake: the KWT matrix is singular");
  } else {
    Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::NaturalOrdering<int>> ldlt(m);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().array() > 0).all())
      return fail(why, "evolve_snake: LDL^T factorisation of (gamma/dt) I + B failed");
    // keep L and 1/D in plain arrays for the two-column substitutions of every step
    const SparseMatrix& l = ldlt.matrixL().nestedExpression();
    cache->l_col.assign(1, 0);
    cache->l_row.clear();
    cache->l_val.clear();
    for (Index j = 0; j < n; ++j) {
      for (SparseMatrix::InnerIterator e(l, j); e; ++e) {
        if (e.row() <= j || e.value() == 0) continue;
        cache->l_row.push_back(static_cast<int>(e.row()));
        cache->l_val.push_back(e.value());
      }
      cache->l_col.push_back(static_cast<int>(cache->l_row.size()));
    }
    cache->inv_d.resize(n);
    for (Index j = 0; j < n; ++j) cache->inv_d[j] = 1.0 / ldlt.vectorD()[j];
  }
  return true;
}

}  // namespace

Index SnakeSet::add_contour(const Matrix2X& points, bool closed, Real tension, Real rigidity) {
  const Index n0 = n_nodes();
  const Index m = static_cast<Index>(points.cols());
  const Index n = n0 + m;
  x.conservativeResize(2, n);
  x.rightCols(m) = points;
  a.conservativeResize(n);
  b.conservativeResize(n);
  rest_length.conservativeResize(n);
  user_force.conservativeResize(2, n);
  user_force.rightCols(m).setZero();
  anchor_stiffness.conservativeResize(n);
  anchor_stiffness.tail(m).setZero();
  anchor.conservativeResize(2, n);
  anchor.rightCols(m) = points;
  b.tail(m).setConstant(rigidity);
  a.tail(m).setConstant(tension);
  if (!closed && m > 0) a[n - 1] = 0.0;  // no spring after the last node of an open contour
  SnakeContour c;
  c.begin = n0;
  c.size = m;
  c.closed = closed;
  contours.push_back(c);
  for (Index k = 0; k < m; ++k) {
    const bool has_spring = closed || k + 1 < m;
    rest_length[n0 + k] = has_spring ? (x.col(node_at(c, k + 1)) - x.col(n0 + k)).norm() : 0.0;
  }
  return static_cast<Index>(contours.size()) - 1;
}

void SnakeSet::reset_rest_lengths() {
  rest_length.setZero(n_nodes());
  for (const SnakeContour& c : contours)
    for (Index k = 0; k < n_springs(c); ++k)
      rest_length[node_at(c, k)] = (x.col(node_at(c, k + 1)) - x.col(node_at(c, k))).norm();
}

bool SnakeSet::break_after(Index i) {
  for (const SnakeContour& c : contours) {
    if (i < c.begin || i >= c.begin + c.size) continue;
    const Index k = i - c.begin;
    if (!c.closed && k + 1 >= c.size) return false;
    a[i] = 0.0;
    b[i] = 0.0;
    b[node_at(c, k + 1)] = 0.0;
    return true;
  }
  return false;
}

Matrix2X SnakeSet::contour_nodes(Index k) const {
  const SnakeContour& c = contours.at(static_cast<std::size_t>(k));
  return x.middleCols(c.begin, c.size);
}

bool SnakeSet::is_valid(std::string* why) const {
  const Index n = n_nodes();
  if (a.size() != n || b.size() != n || rest_length.size() != n || user_force.cols() != n ||
      anchor_stiffness.size() != n || anchor.cols() != n) {
    std::ostringstream s;
    s << "SnakeSet: array sizes disagree (x " << n << ", a " << a.size() << ", b " << b.size()
      << ", rest_length " << rest_length.size() << ", user_force " << user_force.cols() << ", anchor_stiffness "
      << anchor_stiffness.size() << ", anchor " << anchor.cols() << ")";
    return fail(why, s.str());
  }
  Index next = 0;
  for (std::size_t k = 0; k < contours.size(); ++k) {
    const SnakeContour& c = contours[k];
    std::ostringstream s;
    s << "SnakeSet: contour " << k << " ";
    if (c.begin != next || c.size < 1) {
      s << "must start at node " << next << " and have at least one node (begin " << c.begin << ", size "
        << c.size << ")";
      return fail(why, s.str());
    }
    if (c.closed && c.size < 3) return fail(why, s.str() + "is closed and needs at least 3 nodes");
    if (c.closed && (c.fixed_begin || c.fixed_end)) return fail(why, s.str() + "is closed and cannot have fixed ends");
    next += c.size;
  }
  if (next != n) {
    std::ostringstream s;
    s << "SnakeSet: contours cover " << next << " of " << n << " nodes";
    return fail(why, s.str());
  }
  if (!x.allFinite() || !user_force.allFinite()) return fail(why, "SnakeSet: node positions and user forces must be finite");
  if (!a.allFinite() || !b.allFinite() || !rest_length.allFinite() || (n > 0 && (a.minCoeff() < 0 || b.minCoeff() < 0 || rest_length.minCoeff() < 0)))
    return fail(why, "SnakeSet: a, b and rest_length must be finite and >= 0");
  if (!anchor_stiffness.allFinite() || (n > 0 && anchor_stiffness.minCoeff() < 0))
    return fail(why, "SnakeSet: anchor stiffnesses must be finite and >= 0");
  for (Index i = 0; i < n; ++i)
    if (anchor_stiffness[i] != 0 && !anchor.col(i).allFinite())
      return fail(why, "SnakeSet: the anchor of node " + std::to_string(i) + " is not finite");
  return true;
}

bool SnakeOptions::is_valid(std::string* why) const {
  if (!std::isfinite(gamma_over_dt) || gamma_over_dt <= 0)
    return fail(why, "SnakeOptions.gamma_over_dt must be finite and > 0");
  if (!std::isfinite(p)) return fail(why, "SnakeOptions.p must be finite");
  if (max_iterations < 1) return fail(why, "SnakeOptions.max_iterations must be >= 1");
  if (!std::isfinite(tolerance) || tolerance < 0) return fail(why, "SnakeOptions.tolerance must be finite and >= 0");
  if (convergence_history < 0) return fail(why, "SnakeOptions.convergence_history must be >= 0");
  if (!std::isfinite(max_step) || max_step < 0) return fail(why, "SnakeOptions.max_step must be finite and >= 0");
  return true;
}

void snake_tension_forces(const SnakeSet& set, Matrix2X* alpha) {
  alpha->setZero(2, set.n_nodes());
  const Real* x = set.x.data();
  Real* out = alpha->data();
  for (const SnakeContour& c : set.contours) {
    const Index springs = n_springs(c);
    for (Index k = 0; k < springs; ++k) {
      const Index i = c.begin + k, j = k + 1 == c.size ? c.begin : i + 1;
      const Real a = set.a[i], l = set.rest_length[i];
      const Real rx = x[2 * j] - x[2 * i], ry = x[2 * j + 1] - x[2 * i + 1];
      const Real len2 = rx * rx + ry * ry;
      // eq. 9: the spring pushes only when compressed (|r| < l)
      if (a == 0 || !(len2 < l * l) || len2 == 0) continue;
      const Real len = std::sqrt(len2);
      // eq. 8: a e r / |r| on node i, minus that on node j (the force the spring exerts: it pushes
      // the two nodes apart)
      const Real s = a * (len - l) / len;
      out[2 * i] += s * rx;
      out[2 * i + 1] += s * ry;
      out[2 * j] -= s * rx;
      out[2 * j + 1] -= s * ry;
    }
  }
}

void snake_rigidity_forces(const SnakeSet& set, const Matrix2X& x, Matrix2X* beta) {
  beta->setZero(2, set.n_nodes());
  for (const SnakeContour& c : set.contours) {
    if (c.size < 3) continue;
    for (Index k = first_bend(c); k < end_bend(c); ++k) {
      const Index im = node_at(c, k - 1), i = node_at(c, k), ip = node_at(c, k + 1);
      // b_k d_k (d_k . x): eq. 10 collects these three contributions per node
      const Eigen::Vector2d bend = set.b[i] * (x.col(ip) - 2.0 * x.col(i) + x.col(im));
      beta->col(im) += bend;
      beta->col(i) -= 2.0 * bend;
      beta->col(ip) += bend;
    }
  }
}

SnakeSummary evolve_snake(const Potential& potential, const SnakeOptions& o, SnakeSet* set) {
  SnakeSummary summary;
  std::string why;
  if (!set) {
    summary.status = Status::error("evolve_snake: no SnakeSet given");
    return summary;
  }
  if (!o.is_valid(&why) || !set->is_valid(&why)) {
    summary.status = Status::error(why);
    return summary;
  }
  if (potential.empty()) {
    summary.status = Status::error("evolve_snake: the potential is empty");
    return summary;
  }
  const bool kwt = o.model == SnakeModel::kass_witkin_terzopoulos;
  if (kwt) {
    for (std::size_t k = 0; k < set->contours.size(); ++k) {
      const SnakeContour& c = set->contours[k];
      if (!c.closed && c.size < 4) {
        std::ostringstream s;
        s << "evolve_snake: the KWT model needs open contours of at least 4 nodes (contour " << k << " has "
          << c.size << ")";
        summary.status = Status::error(s.str());
        return summary;
      }
    }
  }
  const Index n = set->n_nodes();
  if (n == 0) return summary;

  // factor once per contour set: reuse while nothing the matrix depends on has changed
  if (!set->solver || !set->solver->matches(*set, o)) {
    auto cache = std::make_shared<SnakeSolverCache>();
    if (!factor(*set, o, cache.get(), &why)) {
      summary.status = Status::error(why);
      return summary;
    }
    set->solver = std::move(cache);
    ++set->n_factorizations;
    ++summary.factorizations;
  }
  const SnakeSolverCache& solver = *set->solver;

  // end-node force rules of the KWT model (skimage): zero at fixed ends, doubled at free ends
  std::vector<Real> kwt_force_scale;
  if (kwt) {
    kwt_force_scale.assign(n, 1.0);
    for (const SnakeContour& c : set->contours) {
      if (c.closed) continue;
      kwt_force_scale[c.begin] = c.fixed_begin ? 0.0 : 2.0;
      kwt_force_scale[c.begin + c.size - 1] = c.fixed_end ? 0.0 : 2.0;
    }
  }

  Matrix2X& x = set->x;
  Matrix2X alpha(2, n), grad(2, n), rhs(2, n), dx(2, n);
  Eigen::Matrix<Real, Eigen::Dynamic, 2> lu_rhs;
  const int history = o.convergence_history;
  std::vector<Matrix2X> saved(static_cast<std::size_t>(history), Matrix2X(2, n));

  for (int it = 0; it < o.max_iterations; ++it) {
    // right-hand side: (gamma/dt) x + alpha(x) + f(x), f = -p grad P + f^u (eq. 12, 13 with the
    // signs that make springs restoring and forces downhill; docs/snakes.md)
    potential.gradients(x, grad);
    rhs = -o.p * grad + set->user_force;
    for (Index i = 0; i < n; ++i)
      if (set->anchor_stiffness[i] != 0) rhs.col(i) += set->anchor_stiffness[i] * set->anchor.col(i);
    if (!kwt) {
      snake_tension_forces(*set, &alpha);
      rhs += alpha;
    } else {
      // skimage: f zeroed at fixed and doubled at free open ends; tension is in the matrix
      for (Index i = 0; i < n; ++i) rhs.col(i) *= kwt_force_scale[i];
    }
    rhs += o.gamma_over_dt * x;
    if (kwt) {
      lu_rhs = rhs.transpose();
      rhs = solver.lu.solve(lu_rhs).transpose();
    } else {
      for (Index i = 0; i < n; ++i)
        if (solver.fixed[i]) rhs.col(i) = x.col(i);
      for (const Triplet& e : solver.fixed_coupling) rhs.col(e.row()) -= e.value() * x.col(e.col());
      solver.ldlt_solve(&rhs);
    }

    // move, optionally with the soft step cap, and measure the largest motion
    dx = rhs - x;
    if (o.max_step > 0) dx = o.max_step * (dx / o.max_step).array().tanh().matrix();
    for (Index i = 0; i < n; ++i)
      if (solver.fixed[i]) dx.col(i).setZero();
    x += dx;
    const Real max_motion = std::sqrt(dx.colwise().squaredNorm().maxCoeff());
    summary.iterations = it + 1;
    summary.final_max_motion = max_motion;

    if (history == 0) {
      if (max_motion < o.tolerance) {
        summary.converged = true;
        break;
      }
      continue;
    }
    // skimage's test: the contour came back near one of the last `history` iterates
    const int j = it % (history + 1);
    if (j < history) {
      saved[static_cast<std::size_t>(j)] = x;
      continue;
    }
    Real dist = std::numeric_limits<Real>::infinity();
    for (const Matrix2X& s : saved) dist = std::min(dist, (s - x).cwiseAbs().colwise().sum().maxCoeff());
    if (dist < o.tolerance) {
      summary.converged = true;
      break;
    }
  }
  return summary;
}

namespace {

// `steps` equal arc-length steps along the polyline (open: steps + 1 points, closed: steps)
Matrix2X resample_steps(const Matrix2X& points, Index steps, bool closed) {
  const Index m = static_cast<Index>(points.cols());
  const Index n_seg = closed ? m : m - 1;
  std::vector<Real> cum(static_cast<std::size_t>(n_seg) + 1, 0.0);
  for (Index s = 0; s < n_seg; ++s) cum[s + 1] = cum[s] + (points.col((s + 1) % m) - points.col(s)).norm();
  const Real length = cum.back();
  const Index n_out = closed ? steps : steps + 1;
  Matrix2X out(2, n_out);
  if (length == 0) {
    for (Index k = 0; k < n_out; ++k) out.col(k) = points.col(0);
    return out;
  }
  Index seg = 0;
  for (Index k = 0; k < n_out; ++k) {
    const Real s = length * static_cast<Real>(k) / static_cast<Real>(steps);
    while (seg + 1 < n_seg && cum[seg + 1] < s) ++seg;
    const Real seg_len = cum[seg + 1] - cum[seg];
    const Real t = seg_len > 0 ? std::clamp((s - cum[seg]) / seg_len, Real(0), Real(1)) : 0.0;
    out.col(k) = (1 - t) * points.col(seg) + t * points.col((seg + 1) % m);
  }
  return out;
}

}  // namespace

Matrix2X resample_polyline_count(const Matrix2X& points, Index count, bool closed) {
  if (points.cols() < 2 || count < (closed ? 3 : 2)) return points;
  return resample_steps(points, closed ? count : count - 1, closed);
}

Matrix2X resample_polyline(const Matrix2X& points, Real spacing, bool closed) {
  const Index m = static_cast<Index>(points.cols());
  if (m < 2 || !(spacing > 0)) return points;
  Real length = 0;
  for (Index s = 0; s < (closed ? m : m - 1); ++s) length += (points.col((s + 1) % m) - points.col(s)).norm();
  if (length == 0) return points.leftCols(1);
  return resample_steps(points, std::max<Index>(closed ? 3 : 1, static_cast<Index>(std::lround(length / spacing))), closed);
}

}  // namespace physface
