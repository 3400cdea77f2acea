// The static solvers against the dynamic relaxation and against their own convergence theory:
// Newton converges quadratically to the equilibrium a tightly converged RK2 settle reaches, L-BFGS
// reaches the same point, and a node that nothing holds is one clear error.
#include <gtest/gtest.h>

#include <cmath>

#include "physface/sim/forces.h"
#include "physface/sim/static_solve.h"
#include "physface/sim/step.h"

namespace physface {
namespace {

// a cross-strutted box, bottom fixed, hanging under gravity far enough to stretch some springs past
// their knee (the biphasic law's two slopes are both in play)
FaceModel hanging_box() {
  BoxLatticeSpec spec;
  spec.nx = 4; spec.ny = 4; spec.nz = 3;
  spec.fixed = "bottom";
  spec.springs = {2.0, 20.0, 0.02, 0.0};
  spec.node_mass = 0.05;
  spec.damping = 0.5;
  spec.gravity = Vec3(0, -4, 0);
  FaceModel m;
  EXPECT_TRUE(build_box_lattice(spec, m).ok);
  m.name = "box";
  return m;
}

SimState dynamic_equilibrium(const FaceModel& m) {
  SimOptions opt;
  opt.dt = 0.01;
  EquilibriumOptions eq;
  eq.tol_force = 1e-10;
  eq.tol_speed = 1e-10;
  eq.max_time = 5000;
  SimState s = make_rest_state(m);
  SimScratch scr = make_scratch(m);
  const EquilibriumSummary sum = run_to_equilibrium(m, opt, eq, WatchdogOptions{}, s, scr);
  EXPECT_TRUE(sum.usable()) << sum.message;
  return s;
}

int knee_crossings(const FaceModel& m, const Matrix3X& x) {
  int n = 0;
  for (Index k = 0; k < m.n_springs; ++k)
    n += (x.col(m.spring_j[k]) - x.col(m.spring_i[k])).norm() - m.spring_rest[k] > m.spring_knee[k];
  return n;
}

TEST(StaticSolve, NewtonReachesTheDynamicEquilibriumQuadratically) {
  const FaceModel m = hanging_box();
  const SimState reference = dynamic_equilibrium(m);
  ASSERT_GT(knee_crossings(m, reference.x), 0);
  SimState s = make_rest_state(m);
  SimScratch scr = make_scratch(m);
  StaticOptions opt;
  opt.tol_force = 1e-11;
  const StaticSummary sum = solve_static(m, opt, s, scr);
  ASSERT_TRUE(sum.converged()) << sum.message;
  EXPECT_LT(sum.iterations, 15);
  EXPECT_LT((s.x - reference.x).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_EQ(s.v.cwiseAbs().maxCoeff(), 0.0);
  // quadratic convergence: the last step's order log(r_k) / log(r_k-1), about 2 (1 is linear)
  const auto& h = sum.history;
  ASSERT_GE(h.size(), 3u);
  const Real before = h[h.size() - 2], last = h.back();
  ASSERT_LT(before, 1e-2);
  EXPECT_GT(std::log(last) / std::log(before), 1.6) << before << " -> " << last;
}

TEST(StaticSolve, LbfgsReachesTheSameEquilibrium) {
  const FaceModel m = hanging_box();
  SimState newton = make_rest_state(m), lbfgs = make_rest_state(m);
  SimScratch scr = make_scratch(m);
  StaticOptions opt;
  opt.tol_force = 1e-10;
  ASSERT_TRUE(solve_static(m, opt, newton, scr).converged());
  opt.max_iterations = 20000;
  const StaticSummary sum = solve_static_lbfgs(m, opt, lbfgs, scr);
  ASSERT_TRUE(sum.converged()) << sum.message;
  EXPECT_LT((newton.x - lbfgs.x).cwiseAbs().maxCoeff(), 1e-7);
}

TEST(StaticSolve, AWarmStartAtTheSolutionTakesNoIteration) {
  const FaceModel m = hanging_box();
  SimState s = make_rest_state(m);
  SimScratch scr = make_scratch(m);
  StaticOptions opt;
  opt.tol_force = 1e-10;
  ASSERT_TRUE(solve_static(m, opt, s, scr).converged());
  const StaticSummary again = solve_static(m, opt, s, scr);
  EXPECT_TRUE(again.converged());
  EXPECT_EQ(again.iterations, 0);
}

TEST(StaticSolve, ANodeNothingHoldsIsOneClearError) {
  FaceModel m = hanging_box();
  const Index loose = m.mobile_nodes.back();
  for (Index k = 0; k < m.n_springs; ++k)
    if (m.spring_i[k] == loose || m.spring_j[k] == loose) m.spring_alpha[k] = m.spring_beta[k] = 0;
  m.force_layout = {};  // the fast kernels' copy of the spring constants is stale now
  SimState s = make_rest_state(m);
  SimScratch scr = make_scratch(m);
  const StaticSummary sum = solve_static(m, StaticOptions{}, s, scr);
  EXPECT_EQ(sum.stop, StaticStop::singular);
  EXPECT_NE(sum.message.find("node " + std::to_string(loose) + " has no stiffness"), std::string::npos) << sum.message;
  EXPECT_TRUE(s.x.allFinite());
}

}  // namespace
}  // namespace physface
