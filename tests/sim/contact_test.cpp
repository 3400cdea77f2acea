// The lids' contact terms (issue 18): a node pressed onto an eyeball, and two lid margins pressed
// together, against their closed-form equilibria; the forces against finite differences of the
// energy; Newton's quadratic convergence with a contact active (which needs the contact's tangent).
#include <gtest/gtest.h>

#include <cmath>

#include "../support/fixtures.h"
#include "physface/sim/forces.h"
#include "physface/sim/static_solve.h"
#include "physface/sim/step.h"

namespace physface {
namespace {

constexpr Real kAlpha = 2.0, kContact = 40.0, kMass = 0.1, kGravity = 30.0;

// node 1 hangs on a spring (rest length 1) from fixed node 0 at (0, 0, 3) under gravity -z, above a
// ball of contact radius 1.5 at the origin; node 2 (fixed) and node 3 hang likewise beside it
FaceModel hanging_on_a_ball() {
  FaceModel m = test::make_model({Vec3(0, 0, 3), Vec3(0, 0, 2), Vec3(0.6, 0, 3), Vec3(0.6, 0, 2)}, {true, false, true, false},
                                 {{0, 1}, {2, 3}}, LayerParams{kAlpha, kAlpha, 0.0, 0.0}, kMass, 0.5,
                                 Vec3(0, 0, -kGravity));
  m.has_eyes = true;
  m.contact_ball[0] = {Vec3::Zero(), 1.5};
  m.contact_ball[1] = {Vec3(0.6, 0, -50), 1.0};  // far away: node 3 never touches it
  m.contact_nodes = {1, 3};
  m.contact_node_ball = {0, 1};
  m.contact_stiffness = kContact;
  return m;
}

// Newton from rest to a residual far below any test's tolerance
SimState solved(const FaceModel& m, SimScratch& scr, StaticSummary* sum) {
  SimState s = make_rest_state(m);
  StaticOptions opt;
  opt.tol_force = 1e-12;
  *sum = solve_static(m, opt, s, scr);
  return s;
}

// where node 1 rests: alpha (2 - z) + k (R - z) = m g on the axis
Real analytic_rest_height() { return (2 * kAlpha + kContact * 1.5 - kMass * kGravity) / (kAlpha + kContact); }

TEST(EyeContact, ANodePressedOntoTheBallRestsWhereTheForcesBalance) {
  const FaceModel m = hanging_on_a_ball();
  ASSERT_TRUE(m.has_eye_contact());
  // without the ball it would hang at z = 2 - m g / alpha = 0.5, inside it
  ASSERT_LT(2 - kMass * kGravity / kAlpha, 1.5);
  SimScratch scr = make_scratch(m);
  StaticSummary sum;
  const SimState s = solved(m, scr, &sum);
  ASSERT_TRUE(sum.converged()) << sum.message;
  EXPECT_NEAR(s.x(2, 1), analytic_rest_height(), 1e-12);
  EXPECT_NEAR(s.x(2, 3), 2 - kMass * kGravity / kAlpha, 1e-12);  // the far ball: no contact
  // the dynamic relaxation (RK2, the paper's) reaches the same rest
  SimState d = make_rest_state(m);
  SimOptions sim;
  sim.dt = 0.01;
  EquilibriumOptions eq;
  eq.tol_force = 1e-10;
  eq.tol_speed = 1e-10;
  eq.max_time = 2000;
  ASSERT_TRUE(run_to_equilibrium(m, sim, eq, WatchdogOptions{}, d, scr).usable());
  EXPECT_NEAR(d.x(2, 1), analytic_rest_height(), 1e-8);
}

TEST(EyeContact, ForcesAreMinusTheEnergyGradientInAndOutOfContact) {
  FaceModel m = hanging_on_a_ball();
  m.lid_pairs = {{1, 3}};  // node 1 "upper", node 3 "lower": held lid_gap apart along e
  m.lid_pair_dir = {Vec3(-0.6, 0.3, 0.74).normalized()};
  m.lid_gap = 0.05;
  Matrix3X x = m.node_rest;
  x.col(1) = Vec3(0.3, -0.4, 1.1);  // inside the ball (0.3 deep)
  x.col(3) = Vec3(0.5, -0.3, 1.4);  // the pair crossed: g < 0
  ASSERT_LT((x.col(1) - x.col(3)).dot(m.lid_pair_dir[0]), 0.0);
  Matrix3X f = Matrix3X::Zero(3, m.n_nodes);
  add_contact_forces(m, x.data(), f.data());
  const Real h = 1e-6;
  for (Index n : {1, 3})
    for (int k = 0; k < 3; ++k) {
      Matrix3X xp = x, xm = x;
      xp(k, n) += h;
      xm(k, n) -= h;
      const Real dE = (contact_energy(m, xp.data()) - contact_energy(m, xm.data())) / (2 * h);
      EXPECT_NEAR(f(k, n), -dE, 1e-7) << "node " << n << " axis " << k;
    }
  EXPECT_GT(f.col(1).norm(), 1.0);  // the terms are active here
  // out of contact: no force, no energy
  Matrix3X free = m.node_rest;
  f.setZero();
  add_contact_forces(m, free.data(), f.data());
  EXPECT_EQ(f.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(contact_energy(m, free.data()), 0.0);
}

TEST(EyeContact, LidPairsMeetAtTheirGapAndNewtonConvergesInAFewSteps) {
  // the "upper" node 1 (z = 0.5) is tied by a spring to fixed node 0 below it at z = -1, the
  // "lower" node 3 (z = -0.5) to fixed node 2 above it at z = 1, both springs of rest length 0.9:
  // alone they would cross, to z = -0.1 and 0.1. The pair's contact holds them apart: by symmetry
  // z1 = -z3, alpha (z1 + 0.1) = k (gap - 2 z1)
  FaceModel m = test::make_model({Vec3(0, 0, -1), Vec3(0, 0, 0.5), Vec3(0, 0, 1), Vec3(0, 0, -0.5)},
                                 {true, false, true, false}, {{0, 1}, {2, 3}}, LayerParams{kAlpha, kAlpha, 0.0, 0.0},
                                 kMass, 0.5);
  m.spring_rest = {0.9, 0.9};
  m.has_eyes = true;
  m.contact_ball[0] = {Vec3(0, 50, 0), 1.0};
  m.contact_ball[1] = {Vec3(0, -50, 0), 1.0};
  m.contact_nodes = {1};
  m.contact_node_ball = {0};
  m.contact_stiffness = kContact;
  m.lid_pairs = {{1, 3}};
  m.lid_pair_dir = {Vec3::UnitZ()};
  m.lid_gap = 0.02;
  SimScratch scr = make_scratch(m);
  StaticSummary sum;
  const SimState s = solved(m, scr, &sum);
  ASSERT_TRUE(sum.converged()) << sum.message;
  const Real z1 = (kContact * m.lid_gap - 0.1 * kAlpha) / (kAlpha + 2 * kContact);
  EXPECT_NEAR(s.x(2, 1), z1, 1e-12);
  EXPECT_NEAR(s.x(2, 3), -z1, 1e-12);
  EXPECT_GT(s.x(2, 1) - s.x(2, 3), 0.0);  // they meet without crossing
  // once the contact is on, the energy is quadratic along the axis: Newton on the exact tangent
  // ends in a few steps (without the pair's cross blocks in the tangent it crawls for dozens)
  EXPECT_LT(sum.iterations, 8);
}

}  // namespace
}  // namespace physface
