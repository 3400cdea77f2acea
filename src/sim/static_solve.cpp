// Static equilibria f(x) = 0 of eq. 4, f = -grad E (springs, volume, drives, gravity).
// Newton: each iteration solves K(x) dx = f(x) with K the exact tangent if its Cholesky factorisation
// succeeds (it is positive definite), else the per-term projected tangent (positive semi-definite,
// shifted if singular); then x += t dx with t halved until the energy falls enough (Armijo). K
// positive definite makes dx a descent direction, so the energy falls every iteration, as it does
// along the damped motion of the dynamic settle. L-BFGS: the same line search on a quasi-Newton
// direction.
#include "physface/sim/static_solve.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "physface/sim/forces.h"
#include "sim/tangent_internal.h"

namespace physface {

const char* static_stop_name(StaticStop stop) {
  switch (stop) {
    case StaticStop::converged: return "converged";
    case StaticStop::max_iterations: return "max_iterations";
    case StaticStop::stalled: return "stalled";
    case StaticStop::singular: return "singular";
  }
  return "?";
}

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// the residual f on the mobile dofs into r; returns the largest node force and its node
Real mobile_residual(const FaceModel& model, const TangentCache& c, const Matrix3X& f, Eigen::VectorXd& r, Index* worst) {
  Real largest = 0;
  *worst = -1;
  for (Index n : model.mobile_nodes) {
    const Index d = c.dof_of_node[n];
    r.segment<3>(d) = f.col(n);
    const Real norm = f.col(n).norm();
    if (!(norm <= largest)) {  // NaN counts as the largest
      largest = norm;
      *worst = n;
    }
  }
  return largest;
}

}  // namespace

StaticSummary solve_static(const FaceModel& model, const StaticOptions& opt, SimState& s, SimScratch& scr) {
  const auto t0 = Clock::now();
  StaticSummary sum;
  TangentCache& c = tangent_cache_for(model, scr);
  Eigen::VectorXd& r = c.rhs;
  Eigen::VectorXd& dx = c.dv;
  Matrix3X& trial = scr.x1;
  const Real* target = s.drive_target.data();
  s.v.setZero();

  auto finish = [&](StaticStop stop, const std::string& why) {
    sum.stop = stop;
    sum.seconds = since(t0);
    std::ostringstream msg;
    msg << "static solve " << static_stop_name(stop) << " after " << sum.iterations << " Newton iterations: largest force "
        << sum.max_force << " (tolerance " << opt.tol_force << ")";
    if (sum.worst_node >= 0 && stop != StaticStop::converged) msg << " at node " << sum.worst_node;
    if (!why.empty()) msg << "; " << why;
    sum.message = msg.str();
    return sum;
  };

  static_forces(model, s.x.data(), target, scr.f.data(), scr.springs);
  sum.max_force = sum.initial_max_force = mobile_residual(model, c, scr.f, r, &sum.worst_node);
  if (!std::isfinite(sum.max_force)) return finish(StaticStop::singular, "the starting state has a NaN or infinite force");
  Real energy = potential_energy(model, s.x.data(), target);
  sum.history.reserve(static_cast<std::size_t>(opt.max_iterations));

  for (int it = 0; it < opt.max_iterations; ++it) {
    if (sum.max_force < opt.tol_force) return finish(StaticStop::converged, "");
    const auto tf = Clock::now();
    // the exact Hessian first (quadratic convergence near the minimum); where it is indefinite
    // (compressed springs, volume curvature on a non-convex stretch of the load path) the
    // per-term projected one, positive semi-definite, so the step still descends
    bool factored = false;
    Real shift = 0;
    for (int pass = 0; pass < 2 && !factored; ++pass) {
      const bool exact = pass == 0;
      std::fill(c.A.valuePtr(), c.A.valuePtr() + c.A.nonZeros(), 0.0);
      add_tangent(model, s.x.data(), c, 1.0, exact);
      // a mobile node that nothing holds makes K singular whatever the shift: name it
      Real mean_diag = 0;
      for (Index n : model.mobile_nodes) {
        const Index d = c.dof_of_node[n];
        const Real trace = c.A.coeff(d, d) + c.A.coeff(d + 1, d + 1) + c.A.coeff(d + 2, d + 2);
        if (!(trace > 0)) {
          sum.worst_node = n;
          return finish(StaticStop::singular, "node " + std::to_string(n) + " has no stiffness (no spring, element or drive holds it)");
        }
        mean_diag += trace / 3;
      }
      mean_diag /= static_cast<Real>(model.mobile_nodes.size());
      if (!c.cholesky_analyzed) {
        // a failed factorisation is an expected outcome here (the exact tangent is indefinite):
        // the solver reports it, CHOLMOD must not print a warning for it
        c.cholesky.cholmod().print = 0;
        c.cholesky.analyzePattern(c.A);
        c.cholesky_analyzed = true;

      }
      auto positive = [&] {
        c.cholesky.factorize(c.A);
        return c.cholesky.info() == Eigen::Success;
      };
      if (positive()) {
        factored = true;
        break;
      }
      if (exact) {
        ++sum.projected;
        continue;
      }
      // the projected K is only semi-definite where a node is held along one line: a small shift
      // of the diagonal, grown until the pivots are positive
      for (int attempt = 0; attempt < 8 && !factored; ++attempt) {
        const Real next = shift == 0 ? 1e-8 * mean_diag : shift * 100;
        for (Index d = 0; d < c.n_dofs; ++d) c.A.coeffRef(d, d) += next - shift;
        shift = next;
        ++sum.shifted;
        factored = positive();
      }
    }
    if (!factored) {
      sum.factor_seconds += since(tf);
      return finish(StaticStop::singular, "the tangent stiffness stays singular with a diagonal shift of " + std::to_string(shift));
    }
    dx = c.cholesky.solve(r);
    sum.factor_seconds += since(tf);

    // backtracking on the energy; f . dx > 0 because K is positive definite after the shift
    const Real slope = -r.dot(dx);
    Real t = 1;
    bool accepted = false;
    Real trial_energy = energy;
    // the energy is a sum of many terms; its rounding bounds how small a decrease can be seen
    const Real noise = 1e-13 * (std::abs(energy) + 1e-300);
    for (int ls = 0; ls < opt.max_line_search; ++ls) {
      trial = s.x;
      for (Index n : model.mobile_nodes) trial.col(n) += t * dx.segment<3>(c.dof_of_node[n]);
      trial_energy = potential_energy(model, trial.data(), target);
      ++sum.energy_evaluations;
      if (std::isfinite(trial_energy) && trial_energy <= energy + opt.armijo * t * slope + noise) {
        accepted = true;
        break;
      }
      t *= 0.5;
    }
    if (!accepted) return finish(StaticStop::stalled, "the line search found no decrease of the energy");
    s.x.swap(trial);
    energy = trial_energy;
    ++sum.iterations;
    static_forces(model, s.x.data(), target, scr.f.data(), scr.springs);
    sum.max_force = mobile_residual(model, c, scr.f, r, &sum.worst_node);
    sum.history.push_back(sum.max_force);
    if (opt.on_iteration) opt.on_iteration(sum.iterations, sum.max_force);
    if (!std::isfinite(sum.max_force)) return finish(StaticStop::singular, "a NaN or infinite force");
  }
  if (sum.max_force < opt.tol_force) return finish(StaticStop::converged, "");
  return finish(StaticStop::max_iterations, "");
}

StaticSummary solve_static_lbfgs(const FaceModel& model, const StaticOptions& opt, SimState& s, SimScratch& scr) {
  const auto t0 = Clock::now();
  StaticSummary sum;
  const std::vector<Index>& mob = model.mobile_nodes;
  const Index nm = static_cast<Index>(mob.size());
  const Index n = 3 * nm;
  const Real* target = s.drive_target.data();
  s.v.setZero();
  // diagonal preconditioner: the small-strain stiffness gathered at each node
  Eigen::VectorXd stiff = Eigen::VectorXd::Zero(model.n_nodes);
  for (Index k = 0; k < model.n_springs; ++k) {
    stiff[model.spring_i[k]] += model.spring_alpha[k];
    stiff[model.spring_j[k]] += model.spring_alpha[k];
  }
  for (const DriveNode& d : model.drives) stiff[d.node] += d.stiffness;
  Eigen::VectorXd dinv(n);
  for (Index i = 0; i < nm; ++i) dinv.segment<3>(3 * i).setConstant(1.0 / std::max(stiff[mob[i]], 1e-9));
  Matrix3X& f = scr.f;
  auto scatter = [&](const Eigen::VectorXd& x) {
    for (Index i = 0; i < nm; ++i) s.x.col(mob[i]) = x.segment<3>(3 * i);
  };
  auto eval = [&](const Eigen::VectorXd& x, Eigen::VectorXd* g) {
    scatter(x);
    ++sum.energy_evaluations;
    static_forces(model, s.x.data(), target, f.data(), scr.springs);
    for (Index i = 0; i < nm; ++i) g->segment<3>(3 * i) = -f.col(mob[i]);
    return potential_energy(model, s.x.data(), target);
  };
  auto max_force = [&](const Eigen::VectorXd& g) {
    Real worst = 0;
    for (Index i = 0; i < nm; ++i) worst = std::max(worst, g.segment<3>(3 * i).norm());
    return worst;
  };
  Eigen::VectorXd x(n), g(n), xn(n), gn(n), q(n), d(n);
  for (Index i = 0; i < nm; ++i) x.segment<3>(3 * i) = s.x.col(mob[i]);
  Real e = eval(x, &g);
  constexpr int kMemory = 12;
  std::vector<Eigen::VectorXd> S(kMemory, Eigen::VectorXd(n)), Y(kMemory, Eigen::VectorXd(n));
  std::vector<Real> rho(kMemory), alpha(kMemory);
  int stored = 0, newest = -1;
  sum.initial_max_force = max_force(g);
  for (int it = 0; it < opt.max_iterations; ++it) {
    sum.max_force = max_force(g);
    if (sum.max_force < opt.tol_force) break;
    q = g;
    for (int k = 0; k < stored; ++k) {
      const int j = (newest - k + kMemory) % kMemory;
      alpha[j] = rho[j] * S[j].dot(q);
      q -= alpha[j] * Y[j];
    }
    if (stored > 0) q = (S[newest].dot(Y[newest]) / Y[newest].dot(dinv.cwiseProduct(Y[newest]))) * dinv.cwiseProduct(q);
    else q = dinv.cwiseProduct(q);
    for (int k = stored - 1; k >= 0; --k) {
      const int j = (newest - k + kMemory) % kMemory;
      q += S[j] * (alpha[j] - rho[j] * Y[j].dot(q));
    }
    d = -q;
    Real gd = g.dot(d);
    if (!(gd < 0)) {
      d = -dinv.cwiseProduct(g);
      gd = g.dot(d);
      stored = 0;
    }
    Real t = 1, en = e;
    bool accepted = false;
    const Real noise = 1e-13 * (std::abs(e) + 1e-300);
    for (int ls = 0; ls < opt.max_line_search; ++ls) {
      xn = x + t * d;
      en = eval(xn, &gn);
      if (std::isfinite(en) && en <= e + opt.armijo * t * gd + noise) {
        accepted = true;
        break;
      }
      t *= 0.5;
    }
    if (!accepted) break;
    newest = (newest + 1) % kMemory;
    S[newest] = xn - x;
    Y[newest] = gn - g;
    const Real sy = S[newest].dot(Y[newest]);
    if (sy > 1e-18) {
      rho[newest] = 1.0 / sy;
      stored = std::min(stored + 1, kMemory);
    } else {
      newest = (newest - 1 + kMemory) % kMemory;
    }
    x.swap(xn);
    g.swap(gn);
    e = en;
    sum.iterations = it + 1;
    if (opt.on_iteration && sum.iterations % 10 == 0) opt.on_iteration(sum.iterations, max_force(g));
  }
  sum.max_force = max_force(g);
  scatter(x);
  sum.stop = sum.max_force < opt.tol_force ? StaticStop::converged : StaticStop::max_iterations;
  sum.seconds = since(t0);
  std::ostringstream msg;
  msg << "L-BFGS " << static_stop_name(sum.stop) << " after " << sum.iterations << " iterations: largest force " << sum.max_force;
  sum.message = msg.str();
  return sum;
}

}  // namespace physface
