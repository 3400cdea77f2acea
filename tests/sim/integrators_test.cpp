// Integrators against a converged reference: measured orders, energy, stability, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "physface/sim/forces.h"
#include "physface/sim/step.h"
#include "support/fixtures.h"

namespace physface {
namespace {

// a small cross-strutted box, bottom fixed, springs well below their knee, under gravity
FaceModel small_lattice(Real damping = 0.3) {
  BoxLatticeSpec spec;
  spec.nx = 3; spec.ny = 3; spec.nz = 3;
  spec.fixed = "bottom";
  spec.springs = {2.0, 20.0, 0.3, 0.0};
  spec.node_mass = 0.05;
  spec.damping = damping;
  spec.gravity = Vec3(0, -1, 0);
  FaceModel m;
  EXPECT_TRUE(build_box_lattice(spec, m).ok);
  m.name = "small";
  return m;
}

SimState perturbed(const FaceModel& m) {
  SimState s = make_rest_state(m);
  for (Index n : m.mobile_nodes) s.v.col(n) = 0.3 * Vec3(std::sin(1.0 + n), std::cos(2.0 * n), std::sin(0.5 * n));
  return s;
}

Matrix3X integrate(const FaceModel& m, Integrator integ, Real dt, Real T) {
  SimOptions opt;
  opt.integrator = integ;
  opt.dt = dt;
  opt.linear_solver = LinearSolver::ldlt;
  SimState s = perturbed(m);
  SimScratch scr = make_scratch(m);
  const auto n = static_cast<long>(std::llround(T / dt));
  for (long k = 0; k < n; ++k) step(m, opt, s, scr);
  return s.x;
}

struct OrderCase { Integrator integrator; double order; double dt0; };

class ConvergenceOrder : public ::testing::TestWithParam<OrderCase> {};

TEST_P(ConvergenceOrder, LogLogSlopeIsWithinThreeTenthsOfTheory) {
  const auto [integ, order, dt0] = GetParam();
  const FaceModel m = small_lattice();
  const Real T = 0.64;
  const Matrix3X ref = integrate(m, Integrator::rk4, dt0 / 64, T);
  std::vector<double> err;
  const std::vector<double> dts{dt0, dt0 / 2, dt0 / 4};
  for (double dt : dts) err.push_back((integrate(m, integ, dt, T) - ref).norm());
  const double slope1 = std::log(err[0] / err[1]) / std::log(2.0);
  const double slope2 = std::log(err[1] / err[2]) / std::log(2.0);
  EXPECT_NEAR(slope2, order, 0.3) << integrator_name(integ) << " errors " << err[0] << " " << err[1] << " " << err[2]
                                  << " first slope " << slope1;
  EXPECT_LT(err[2], err[0]);
}

INSTANTIATE_TEST_SUITE_P(Integrators, ConvergenceOrder,
                         ::testing::Values(OrderCase{Integrator::explicit_euler, 1, 0.01},
                                           OrderCase{Integrator::euler, 1, 0.01},
                                           OrderCase{Integrator::symplectic_euler, 1, 0.01},
                                           OrderCase{Integrator::rk2_midpoint, 2, 0.02},
                                           OrderCase{Integrator::rk2_heun, 2, 0.02},
                                           OrderCase{Integrator::rk4, 4, 0.08},
                                           OrderCase{Integrator::implicit_euler, 1, 0.01}),
                         [](const auto& info) {
                           std::string n = integrator_name(info.param.integrator);
                           for (auto& c : n) if (c == '-') c = '_';
                           return n;
                         });

TEST(Integrators, RungeKuttaBeatsEulerAtEqualStep) {
  const FaceModel m = small_lattice();
  const Matrix3X ref = integrate(m, Integrator::rk4, 0.02 / 64, 0.64);
  const double e_euler = (integrate(m, Integrator::explicit_euler, 0.02, 0.64) - ref).norm();
  const double e_rk2 = (integrate(m, Integrator::rk2_midpoint, 0.02, 0.64) - ref).norm();
  const double e_rk4 = (integrate(m, Integrator::rk4, 0.02, 0.64) - ref).norm();
  EXPECT_LT(e_rk2, e_euler);
  EXPECT_LT(e_rk4, e_rk2);
}

TEST(Integrators, DampedEnergyNeverIncreases) {
  const FaceModel m = small_lattice(0.5);
  SimOptions opt;
  opt.integrator = Integrator::rk4;
  opt.dt = 0.005;
  SimState s = perturbed(m);
  SimScratch scr = make_scratch(m);
  auto energy = [&] { return kinetic_energy(m, s.v.data()) + potential_energy(m, s.x.data(), nullptr); };
  Real last = energy();
  for (int k = 0; k < 2000; ++k) {
    step(m, opt, s, scr);
    const Real e = energy();
    ASSERT_LE(e, last + 1e-10 * std::abs(last)) << "step " << k;
    last = e;
  }
}

TEST(Integrators, PrescribedNodesStayPut) {
  const FaceModel m = small_lattice();
  for (Integrator integ : {Integrator::euler, Integrator::explicit_euler, Integrator::symplectic_euler,
                           Integrator::rk2_midpoint, Integrator::rk2_heun, Integrator::rk4, Integrator::implicit_euler}) {
    SimOptions opt;
    opt.integrator = integ;
    opt.dt = 0.01;
    SimState s = perturbed(m);
    SimScratch scr = make_scratch(m);
    for (int k = 0; k < 50; ++k) step(m, opt, s, scr);
    for (Index n = 0; n < m.n_nodes; ++n)
      if (m.node_inv_mass[n] == 0) {
        EXPECT_EQ(s.x.col(n), m.node_rest.col(n)) << integrator_name(integ);
      }
  }
}

TEST(Integrators, StepsAreDeterministic) {
  const FaceModel m = small_lattice();
  const Matrix3X a = integrate(m, Integrator::rk2_midpoint, 0.02, 2.0);
  const Matrix3X b = integrate(m, Integrator::rk2_midpoint, 0.02, 2.0);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(Real) * a.size()), 0);
}

TEST(Integrators, FastSpringPassMatchesThePlainOne) {
  const FaceModel m = small_lattice();
  SimState s = perturbed(m);
  s.x += 0.05 * s.v;
  Matrix3X f1 = Matrix3X::Zero(3, m.n_nodes), f2 = f1;
  ForceBuffers b = make_force_buffers(m);
  add_spring_forces(m, s.x.data(), f1.data());
  add_spring_forces_fast(m, s.x.data(), f2.data(), b);
  EXPECT_LT((f1 - f2).norm(), 1e-12 * (1 + f1.norm()));
}

TEST(Watchdog, FiresOnADtFarAboveTheStabilityLimitAndNamesARemedy) {
  FaceModel m = small_lattice(0.0);
  SimOptions opt;
  opt.integrator = Integrator::explicit_euler;
  opt.dt = 1.0;
  SimState s = perturbed(m);
  SimScratch scr = make_scratch(m);
  WatchdogReport report;
  const bool ok = run_for(m, opt, WatchdogOptions{}, 200.0, s, scr, &report);
  ASSERT_FALSE(ok);
  EXPECT_LE(s.steps, 200);  // caught within a bounded number of steps
  const std::string msg = watchdog_message(m, opt, s, report);
  EXPECT_NE(msg.find("smaller dt"), std::string::npos) << msg;
  EXPECT_NE(msg.find("implicit"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'small'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--dt 0.25"), std::string::npos) << msg;
  // a refined face steps at a fraction of the scene's sim.dt: the remedy is quoted in the scene's units
  opt.substeps = 4;
  const std::string refined = watchdog_message(m, opt, s, report);
  EXPECT_NE(refined.find("sim.dt = 4 times 0.25"), std::string::npos) << refined;
  EXPECT_NE(refined.find("--dt 1)"), std::string::npos) << refined;
}

TEST(ImplicitEuler, AFailedLinearSolveIsAWatchdogStopAndLeavesTheStateAsItWas) {
  const FaceModel m = small_lattice();
  SimOptions opt;
  opt.integrator = Integrator::implicit_euler;
  opt.dt = 0.02;
  opt.cg_max_iterations = 1;  // far too few for 1e-8
  SimState s = perturbed(m);
  const SimState before = s;
  SimScratch scr = make_scratch(m);
  WatchdogReport r;
  EXPECT_FALSE(run_for(m, opt, WatchdogOptions{}, 1.0, s, scr, &r));
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.what.find("conjugate gradient did not reach"), std::string::npos) << r.what;
  EXPECT_NE(r.what.find("sim.cg_max_iterations = 1"), std::string::npos) << r.what;
  EXPECT_EQ(s.step_failure, SimState::StepFailure::cg_no_convergence);
  EXPECT_EQ(s.x, before.x);  // no half-solved update was applied
  EXPECT_EQ(s.v, before.v);
  // with enough iterations the same run goes through
  opt.cg_max_iterations = 200;
  SimState ok = perturbed(m);
  EXPECT_TRUE(run_for(m, opt, WatchdogOptions{}, 1.0, ok, scr, &r)) << r.what;
}

TEST(ImplicitEuler, AScratchServingAnotherModelRebuildsItsTangent) {
  // one scratch, two models of different sizes in turn: a stale pattern would index the first
  // model's blocks (the cache used to be kept whatever the model)
  const FaceModel small = small_lattice();
  BoxLatticeSpec spec;
  spec.nx = 4; spec.ny = 3; spec.nz = 4;
  spec.fixed = "bottom";
  spec.springs = {2.0, 20.0, 0.3, 0.0};
  spec.node_mass = 0.05;
  spec.damping = 0.3;
  spec.gravity = Vec3(0, -1, 0);
  FaceModel big;
  ASSERT_TRUE(build_box_lattice(spec, big).ok);
  SimOptions opt;
  opt.integrator = Integrator::implicit_euler;
  opt.linear_solver = LinearSolver::ldlt;
  opt.dt = 0.02;
  SimScratch shared = make_scratch(big);
  SimState a = perturbed(small);
  for (int k = 0; k < 5; ++k) step(small, opt, a, shared);
  SimState b = perturbed(big), fresh = perturbed(big);
  SimScratch own = make_scratch(big);
  for (int k = 0; k < 5; ++k) step(big, opt, b, shared), step(big, opt, fresh, own);
  EXPECT_EQ(b.step_failure, SimState::StepFailure::none);
  EXPECT_EQ(b.x, fresh.x);
  EXPECT_EQ(b.v, fresh.v);
}

TEST(ImplicitEuler, StaysBoundedWhereExplicitMethodsDiverge) {
  BoxLatticeSpec spec;
  spec.nx = 4; spec.ny = 3; spec.nz = 4;
  spec.fixed = "bottom";
  spec.springs = {1.0, 1e4, 0.0, 0.0};  // beta / alpha = 10^4, knee at rest: stretched springs are stiff
  spec.node_mass = 0.02;
  spec.damping = 0.5;
  spec.gravity = Vec3(0, -1, 0);
  FaceModel m;
  ASSERT_TRUE(build_box_lattice(spec, m).ok);
  SimOptions opt;
  opt.dt = 0.02;
  for (Integrator integ : {Integrator::explicit_euler, Integrator::rk2_midpoint}) {
    opt.integrator = integ;
    SimState s = make_rest_state(m);
    SimScratch scr = make_scratch(m);
    WatchdogReport r;
    EXPECT_FALSE(run_for(m, opt, WatchdogOptions{}, 20.0, s, scr, &r)) << integrator_name(integ);
  }
  opt.integrator = Integrator::implicit_euler;
  SimState s = make_rest_state(m);
  SimScratch scr = make_scratch(m);
  WatchdogReport r;
  EXPECT_TRUE(run_for(m, opt, WatchdogOptions{}, 20.0, s, scr, &r)) << r.what;
  EXPECT_TRUE(s.x.allFinite());
  // RK2's limit measured by bisection (0.02 diverges, above), then implicit Euler at 10x that limit
  Real lo = 1e-6, hi = 0.02;
  opt.integrator = Integrator::rk2_midpoint;
  for (int k = 0; k < 12; ++k) {
    opt.dt = std::sqrt(lo * hi);
    SimState e = make_rest_state(m);
    SimScratch es = make_scratch(m);
    (run_for(m, opt, WatchdogOptions{}, 2.0, e, es, &r) ? lo : hi) = opt.dt;
  }
  ASSERT_GT(lo, 1e-5);
  opt.integrator = Integrator::implicit_euler;
  opt.dt = 10 * lo;
  SimState big = make_rest_state(m);
  SimScratch bs = make_scratch(m);
  EXPECT_TRUE(run_for(m, opt, WatchdogOptions{}, 20.0, big, bs, &r)) << r.what << " at dt " << opt.dt;
  EXPECT_TRUE(big.x.allFinite() && big.v.allFinite());
  EXPECT_LT((big.x - m.node_rest).colwise().norm().maxCoeff(), m.size());
}

}  // namespace
}  // namespace physface
