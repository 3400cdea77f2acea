// Extreme cases on small models (the bench's extreme suite runs the full-size ones): the watchdog
// stops every diverging explicit run within a bounded number of steps, and implicit Euler stays
// bounded and finite on the same cases.
#include <gtest/gtest.h>

#include <cmath>

#include "physface/mesh/tri_mesh.h"
#include "physface/sim/forces.h"
#include "physface/sim/step.h"

namespace physface {
namespace {

FaceModel lattice(LayerParams springs, Real mass = 0.05) {
  BoxLatticeSpec spec;
  spec.nx = 4; spec.ny = 3; spec.nz = 4;
  spec.fixed = "bottom";
  spec.springs = springs;
  spec.node_mass = mass;
  spec.damping = 0.3;
  spec.gravity = Vec3(0, -1, 0);
  FaceModel m;
  EXPECT_TRUE(build_box_lattice(spec, m).ok);
  m.name = "extreme";
  return m;
}

SimState kicked(const FaceModel& m) {
  SimState s = make_rest_state(m);
  for (Index n : m.mobile_nodes) s.v.col(n) = 0.3 * Vec3(std::sin(1.0 + n), std::cos(2.0 * n), std::sin(0.5 * n));
  return s;
}

struct Outcome {
  bool ok;
  std::int64_t steps;
  Real max_displacement;  // largest distance from the rest lattice (finite runs)
  WatchdogReport report;
};

Outcome run(const FaceModel& m, Integrator integ, Real dt, Real T) {
  SimOptions opt;
  opt.integrator = integ;
  opt.dt = dt;
  opt.linear_solver = LinearSolver::ldlt;
  SimState s = kicked(m);
  SimScratch scr = make_scratch(m);
  Outcome r{};
  r.ok = run_for(m, opt, WatchdogOptions{}, T, s, scr, &r.report);
  r.steps = s.steps;
  r.max_displacement = r.ok ? (s.x - m.node_rest).colwise().norm().maxCoeff() : NAN;
  if (r.ok) {
    EXPECT_TRUE(s.x.allFinite() && s.v.allFinite());
  }
  return r;
}

// RK2's stability limit by bisection (divergence = the watchdog firing within T)
Real rk2_limit(const FaceModel& m, Real T) {
  Real lo = 1e-5, hi = 1.0;
  for (int k = 0; k < 12; ++k) {
    const Real mid = std::sqrt(lo * hi);
    (run(m, Integrator::rk2_midpoint, mid, T).ok ? lo : hi) = mid;
  }
  return lo;
}

// the watchdog checks every 10 steps; a diverging run must stop within this many
constexpr std::int64_t kBoundSteps = 400;

TEST(Extreme, DtAtTwiceTheMeasuredLimitIsStoppedAndImplicitStaysBounded) {
  const FaceModel m = lattice({2.0, 20.0, 0.3, 0.0});
  const Real limit = rk2_limit(m, 5.0);
  ASSERT_GT(limit, 1e-3);
  ASSERT_LT(limit, 0.5);
  const Outcome explicit_run = run(m, Integrator::rk2_midpoint, 2 * limit, 200 * limit);
  EXPECT_FALSE(explicit_run.ok);
  EXPECT_LE(explicit_run.steps, kBoundSteps) << explicit_run.report.what;
  const Outcome implicit_run = run(m, Integrator::implicit_euler, 2 * limit, 5.0);
  EXPECT_TRUE(implicit_run.ok) << implicit_run.report.what;
  EXPECT_LT(implicit_run.max_displacement, m.size());
}

TEST(Extreme, MassesSpanningTenToTheFourAreStoppedAndImplicitStaysBounded) {
  FaceModel m = lattice({2.0, 20.0, 0.3, 0.0});
  const auto nm = static_cast<Index>(m.mobile_nodes.size());
  for (Index q = 0; q < nm; ++q) {
    const Index n = m.mobile_nodes[q];
    const Real frac = q == 0 ? 0.0 : q == 1 ? 1.0 : std::fmod(0.6180339887 * static_cast<Real>(q), 1.0);
    m.node_mass[n] *= std::pow(10.0, 4.0 * frac - 2.0);
    m.node_inv_mass[n] = 1.0 / m.node_mass[n];
  }
  const Outcome explicit_run = run(m, Integrator::rk2_midpoint, 0.02, 20.0);
  EXPECT_FALSE(explicit_run.ok);
  EXPECT_LE(explicit_run.steps, kBoundSteps) << explicit_run.report.what;
  const Outcome implicit_run = run(m, Integrator::implicit_euler, 0.02, 20.0);
  EXPECT_TRUE(implicit_run.ok) << implicit_run.report.what;
  EXPECT_LT(implicit_run.max_displacement, m.size());
}

TEST(Extreme, StiffRatioTenToTheFourIsStoppedQuickly) {
  const FaceModel m = lattice({1.0, 1e4, 0.0, 0.0}, 0.02);
  for (Integrator integ : {Integrator::explicit_euler, Integrator::rk2_midpoint}) {
    const Outcome r = run(m, integ, 0.02, 20.0);
    EXPECT_FALSE(r.ok) << integrator_name(integ);
    EXPECT_LE(r.steps, kBoundSteps) << integrator_name(integ);
  }
}

// a flat patch with one interior surface edge collapsed to 0.5% of its length: sliver triangles and
// nearly flat tetrahedra and prisms under them
FaceModel degenerate_patch() {
  TriMesh mesh = make_flat_patch(6, 5, 1.0);
  const Index v = 2 * 6 + 2, u = v + 1;
  mesh.vertices.col(v) = mesh.vertices.col(u) + 0.005 * (mesh.vertices.col(v) - mesh.vertices.col(u));
  // the Fig. 4 patch's tissue at a 1 cm spacing (volume weights a fifth / a quarter of the face's,
  // the stiffer early knee in the muscle layer; the face's defaults make these slivers stiff)
  LatticeSpec spec;
  spec.dermis_depth = 0.2;
  spec.fascia_depth = 0.5;
  spec.bone_depth = 0.9;
  spec.normal_smoothing = 4;
  spec.dermis.volume = 1.0;
  spec.subcutaneous.volume = 0.5;
  spec.muscle = {0.4, 4.0, 0.2, 0.0};
  FaceModel m;
  std::vector<std::string> warnings;
  EXPECT_TRUE(build_face_model("degenerate", mesh, spec, m, warnings).ok);
  m.name = "degenerate";
  return m;
}

TEST(Extreme, NearlyFlatElementsStayBoundedOrAreStoppedAndImplicitCopes) {
  const FaceModel m = degenerate_patch();
  Real smallest = 1e300, mean = 0;
  for (const VolumeElement& e : m.volumes) smallest = std::min(smallest, std::abs(e.rest_volume)), mean += std::abs(e.rest_volume);
  mean /= static_cast<Real>(m.volumes.size());
  ASSERT_LT(smallest, 0.02 * mean);  // the fixture really is degenerate
  // measured: at the default dt explicit RK2 copes (the slivers' springs are short, not stiff)
  const Outcome explicit_run = run(m, Integrator::rk2_midpoint, 0.02, 20.0);
  EXPECT_TRUE(explicit_run.ok) << explicit_run.report.what;
  EXPECT_LT(explicit_run.max_displacement, m.size());
  // at 4x the default dt it diverges, and the watchdog stops it in bounded time
  const Outcome fast = run(m, Integrator::rk2_midpoint, 0.08, 20.0);
  EXPECT_FALSE(fast.ok);
  EXPECT_LE(fast.steps, kBoundSteps) << fast.report.what;
  const Outcome implicit_run = run(m, Integrator::implicit_euler, 0.02, 20.0);
  EXPECT_TRUE(implicit_run.ok) << implicit_run.report.what;
  EXPECT_LT(implicit_run.max_displacement, m.size());
}

}  // namespace
}  // namespace physface
