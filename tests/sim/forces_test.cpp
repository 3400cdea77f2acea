// Analytic checks of the force terms (T&W90 eq. 1-3, §3.3).
#include <gtest/gtest.h>

#include "physface/sim/forces.h"
#include "physface/sim/step.h"
#include "support/fixtures.h"

namespace physface {
namespace {

TEST(BiphasicSpring, SwitchesStiffnessExactlyAtTheKnee) {
  const Real alpha = 1.0, beta = 10.0, knee = 0.2;
  // continuous law: slope alpha up to the knee, beta beyond, no jump
  EXPECT_DOUBLE_EQ(biphasic_tension(0.1, alpha, beta, knee, SpringLaw::continuous), 0.1);
  EXPECT_DOUBLE_EQ(biphasic_tension(knee, alpha, beta, knee, SpringLaw::continuous), alpha * knee);
  const Real eps = 1e-9;
  const Real below = biphasic_tension(knee - eps, alpha, beta, knee, SpringLaw::continuous);
  const Real above = biphasic_tension(knee + eps, alpha, beta, knee, SpringLaw::continuous);
  EXPECT_NEAR((above - alpha * knee) / eps, beta, 1e-4);
  EXPECT_NEAR((alpha * knee - below) / eps, alpha, 1e-4);
  // the paper's law: the stiffness itself jumps, c = alpha for e <= e_c and beta for e > e_c
  EXPECT_DOUBLE_EQ(biphasic_tension(knee, alpha, beta, knee, SpringLaw::paper), alpha * knee);
  EXPECT_DOUBLE_EQ(biphasic_tension(knee + eps, alpha, beta, knee, SpringLaw::paper), beta * (knee + eps));
  // compression always uses alpha
  EXPECT_DOUBLE_EQ(biphasic_tension(-0.5, alpha, beta, knee, SpringLaw::paper), -0.5);
}

TEST(SpringForce, IsEquation1AlongTheSpring) {
  auto m = test::make_model({Vec3(0, 0, 0), Vec3(2, 0, 0)}, {true, false}, {{0, 1}}, {3.0, 3.0, 0.0, 0.0});
  Matrix3X x = m.node_rest;
  x(0, 1) = 2.5;  // stretched by 0.5
  Matrix3X f = Matrix3X::Zero(3, 2);
  add_spring_forces(m, x.data(), f.data());
  EXPECT_NEAR(f(0, 1), -1.5, 1e-12);  // pulls node 1 back toward node 0
  EXPECT_NEAR(f(0, 0), 1.5, 1e-12);
  EXPECT_NEAR(f.row(1).norm() + f.row(2).norm(), 0, 1e-12);
}

TEST(SpringForce, IsMinusTheEnergyGradientUnderBothLawsOnBothSidesOfTheKnee) {
  // three springs from a free node to fixed ones, stretched to strains below the knee, above it and
  // in compression; the paper's law has a force jump at the knee, so no point sits on it
  const LayerParams p{1.5, 12.0, 0.1, 0.0};
  for (SpringLaw law : {SpringLaw::continuous, SpringLaw::paper}) {
    SCOPED_TRACE(law == SpringLaw::paper ? "paper" : "continuous");
    auto m = test::make_model({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.2, 0.3, 1)},
                              {true, true, true, false}, {{3, 0}, {3, 1}, {3, 2}}, p);
    m.spring_law = law;
    for (const Vec3& at : {Vec3(0.25, 0.3, 1.06), Vec3(0.1, 0.2, 1.4), Vec3(0.3, 0.4, 0.7)}) {
      Matrix3X x = m.node_rest;
      x.col(3) = at;
      int above = 0;
      for (Index k = 0; k < m.n_springs; ++k) {
        const Real e = (x.col(m.spring_j[k]) - x.col(m.spring_i[k])).norm() - m.spring_rest[k];
        ASSERT_GT(std::abs(e - m.spring_knee[k]), 1e-3);  // not on the paper law's jump
        above += e > m.spring_knee[k];
      }
      Matrix3X f = Matrix3X::Zero(3, m.n_nodes);
      add_spring_forces(m, x.data(), f.data());
      const Real h = 1e-6;
      for (int k = 0; k < 3; ++k) {
        Matrix3X xp = x, xm = x;
        xp(k, 3) += h;
        xm(k, 3) -= h;
        const Real dE = (potential_energy(m, xp.data(), nullptr) - potential_energy(m, xm.data(), nullptr)) / (2 * h);
        EXPECT_NEAR(f(k, 3), -dE, 1e-6) << "axis " << k << ", " << above << " springs past the knee";
      }
    }
  }
}

TEST(SpringUnderGravity, StretchesByMgOverC) {
  const Real mass = 0.02, c = 0.49, g = 1.0;
  auto m = test::make_model({Vec3(0, 0, 0), Vec3(0, -1, 0)}, {true, false}, {{0, 1}}, {c, c, 0.0, 0.0}, mass, 0.5,
                            Vec3(0, -g, 0));
  SimState s = make_rest_state(m);
  SimScratch scr = make_scratch(m);
  SimOptions opt;
  EquilibriumOptions eq;
  eq.tol_speed = 1e-10;
  eq.tol_force = 1e-12;
  const auto sum = run_to_equilibrium(m, opt, eq, WatchdogOptions{}, s, scr);
  ASSERT_TRUE(sum.usable()) << sum.message;
  EXPECT_NEAR(-(s.x(1, 1) + 1.0), mass * g / c, 1e-9);
}

VolumeElement make_element(FaceModel& m, std::initializer_list<Index> nodes) {
  VolumeElement e;
  e.n_nodes = static_cast<std::uint8_t>(nodes.size());
  std::copy(nodes.begin(), nodes.end(), e.node.begin());
  e.stiffness = 5.0;
  e.rest_volume = element_volume(e, m.node_rest.data());
  return e;
}

TEST(VolumeForce, GradientMatchesFiniteDifferencesOfTheEnergy) {
  auto m = test::make_model({Vec3(0, 0, 1), Vec3(1, 0, 1), Vec3(0, 1, 1), Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)},
                            std::vector<bool>(6, false), {}, {});
  m.volumes.push_back(make_element(m, {0, 1, 2, 3, 4, 5}));
  EXPECT_NEAR(std::abs(m.volumes[0].rest_volume), 0.5, 1e-12);  // a unit right prism of half-square base
  Matrix3X x = m.node_rest;
  x(2, 0) -= 0.3;
  x(0, 4) += 0.2;
  Matrix3X f = Matrix3X::Zero(3, 6);
  add_volume_forces(m, x.data(), f.data());
  const Real h = 1e-6;
  for (Index n = 0; n < 6; ++n)
    for (int k = 0; k < 3; ++k) {
      Matrix3X xp = x, xm = x;
      xp(k, n) += h;
      xm(k, n) -= h;
      const Real dE = (potential_energy(m, xp.data(), nullptr) - potential_energy(m, xm.data(), nullptr)) / (2 * h);
      EXPECT_NEAR(f(k, n), -dE, 1e-6);
    }
}

// a compressed element, held only by its volume term and damping, returns to its rest volume
void expect_volume_recovers(std::vector<Vec3> nodes, std::vector<bool> fixed, std::initializer_list<Index> ids,
                            Index squeezed) {
  auto m = test::make_model(nodes, fixed, {}, {}, 1.0, 2.0);
  m.volumes.push_back(make_element(m, ids));
  SimState s = make_rest_state(m);
  s.x(2, squeezed) *= 0.6;  // squash toward the base
  SimScratch scr = make_scratch(m);
  SimOptions opt;
  opt.dt = 0.01;
  EquilibriumOptions eq;
  eq.tol_speed = 1e-9;
  eq.tol_force = 1e-10;
  const auto sum = run_to_equilibrium(m, opt, eq, WatchdogOptions{}, s, scr);
  ASSERT_TRUE(sum.usable()) << sum.message;
  EXPECT_NEAR(element_volume(m.volumes[0], s.x.data()), m.volumes[0].rest_volume, 1e-8);
}

TEST(VolumeForce, CompressedTetrahedronRegainsItsRestVolume) {
  expect_volume_recovers({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.3, 0.3, 1)}, {true, true, true, false},
                         {0, 1, 2, 3}, 3);
}

TEST(VolumeForce, CompressedPrismRegainsItsRestVolume) {
  expect_volume_recovers({Vec3(0, 0, 1), Vec3(1, 0, 1), Vec3(0, 1, 1), Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)},
                         {false, true, true, true, true, true}, {0, 1, 2, 3, 4, 5}, 0);
}

}  // namespace
}  // namespace physface
