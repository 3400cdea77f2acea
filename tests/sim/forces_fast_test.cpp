// The fast (SIMD, layout-driven) force paths against the plain reference loops, on the real face
// model and on hand-built models, for every instruction-set path this machine can run.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "physface/app/session.h"
#include "support/default_face.h"
#include "physface/sim/forces.h"
#include "physface/sim/step.h"
#include "sim/forces_internal.h"
#include "support/fixtures.h"

namespace physface {
namespace {

using detail::ForceIsa;

const World& face() { return test::default_face(); }

// every node (fixed ones too) moved by up to `amount` in each coordinate, reproducibly
Matrix3X perturbed(const FaceModel& m, Real amount, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<Real> u(-amount, amount);
  Matrix3X x = m.node_rest;
  for (Index n = 0; n < m.n_nodes; ++n)
    for (int c = 0; c < 3; ++c) x(c, n) += u(rng);
  return x;
}

// largest deviation relative to the largest reference entry
Real rel_diff(const Matrix3X& a, const Matrix3X& ref) {
  return (a - ref).cwiseAbs().maxCoeff() / std::max<Real>(ref.cwiseAbs().maxCoeff(), 1e-300);
}

// runs `check` once per instruction-set path this CPU supports, restoring the default afterwards
template <class F>
void for_each_isa(F check) {
  const ForceIsa best = detail::best_force_isa();
  for (ForceIsa isa : {ForceIsa::scalar, ForceIsa::avx2, ForceIsa::avx512}) {
    if (static_cast<int>(isa) > static_cast<int>(best)) continue;
    ASSERT_EQ(detail::set_force_isa(isa), isa);
    SCOPED_TRACE(detail::force_isa_name(isa));
    check();
  }
  detail::set_force_isa(best);
}

// the reference static force: gravity, then the plain spring, volume, drive and eye contact loops
Matrix3X reference_static(const FaceModel& m, const Matrix3X& x, const Matrix3X& target) {
  Matrix3X f(3, m.n_nodes);
  for (Index n = 0; n < m.n_nodes; ++n) f.col(n) = m.has_gravity ? Vec3(m.node_mass[n] * m.gravity) : Vec3::Zero();
  add_spring_forces(m, x.data(), f.data());
  add_volume_forces(m, x.data(), f.data());
  add_drive_forces(m, x.data(), target.data(), f.data());
  if (m.has_eye_contact()) add_contact_forces(m, x.data(), f.data());
  return f;
}

// the fast spring forces of `m` at x against the plain pass, on every instruction-set path
void expect_fast_springs_match_plain(const FaceModel& m, const Matrix3X& x) {
  Matrix3X ref = Matrix3X::Zero(3, m.n_nodes);
  add_spring_forces(m, x.data(), ref.data());
  ASSERT_GT(ref.cwiseAbs().maxCoeff(), 0);
  for_each_isa([&] {
    Matrix3X f = Matrix3X::Zero(3, m.n_nodes);
    ForceBuffers b = make_force_buffers(m);
    add_spring_forces_fast(m, x.data(), f.data(), b);
    EXPECT_LT(rel_diff(f, ref), 1e-12);
  });
}

TEST(FastForces, ManySpringClassesUseTheGatherPathAndStayExact) {
  // the fans and plain list look their parameters up in a class table: the face and the box lattice
  // have a handful of classes (register permutes); a model with a different stiffness on every
  // spring has thousands (gathers). Both laws, every instruction-set path.
  FaceModel m = test::spring_box(6, 5, 4);
  ASSERT_LE(m.force_layout.n_classes, 8);
  std::mt19937 rng(7);
  std::uniform_real_distribution<Real> u(0.5, 1.5);
  for (Index k = 0; k < m.n_springs; ++k) {
    m.spring_alpha[k] *= u(rng);
    m.spring_beta[k] = m.spring_alpha[k] * 10 * u(rng);
    m.spring_knee[k] = 0.01 * u(rng) * m.spring_rest[k];
  }
  build_force_layout(m);
  ASSERT_GT(m.force_layout.n_classes, 100);
  // stretched past the knee and compressed: both phases of eq. 3
  const Matrix3X x = perturbed(m, 0.2, 11);
  for (SpringLaw law : {SpringLaw::continuous, SpringLaw::paper}) {
    m.spring_law = law;
    expect_fast_springs_match_plain(m, x);
  }
}

// springs of `m` between a and b (either order)
Index count_springs(const FaceModel& m, Index a, Index b) {
  Index n = 0;
  for (Index k = 0; k < m.n_springs; ++k)
    n += (m.spring_i[k] == a && m.spring_j[k] == b) || (m.spring_i[k] == b && m.spring_j[k] == a);
  return n;
}

TEST(OffsetRuns, TakeEveryBoxLatticeSpringAndMatchThePlainPass) {
  // the box lattice's springs join nodes i and i + d along its rows: every one goes to a run, and
  // the runs' forces equal the plain loop's on both laws and every instruction-set path
  FaceModel m = test::spring_box(7, 5, 4);
  const ForceLayout& L = m.force_layout;
  ASSERT_TRUE(L.parts.empty());
  EXPECT_EQ(L.run_springs, m.n_springs);
  EXPECT_EQ(L.fan_slots + L.spring_slots, 0);
  for (const ForceLayout::OffsetRun& r : L.runs) {
    EXPECT_EQ(r.slots % ForceLayout::kBlock, 0);
    EXPECT_EQ(r.lo % ForceLayout::kBlock, 0);  // first ends' packs aligned in the window
    EXPECT_LE(r.lo + r.slots + r.d, L.run_window);
  }
  const Matrix3X x = perturbed(m, 0.2, 3);  // past the knee and compressed
  for (SpringLaw law : {SpringLaw::continuous, SpringLaw::paper}) {
    m.spring_law = law;
    Matrix3X ref = Matrix3X::Zero(3, m.n_nodes);
    add_spring_forces(m, x.data(), ref.data());
    ASSERT_GT(ref.cwiseAbs().maxCoeff(), 0);
    for_each_isa([&] {
      ForceBuffers b = make_force_buffers(m);
      for (int call = 0; call < 2; ++call) {  // the window's accumulators are left clear
        Matrix3X f = Matrix3X::Constant(3, m.n_nodes, 1.0);
        add_spring_forces_fast(m, x.data(), f.data(), b);
        EXPECT_LT(rel_diff(f - Matrix3X::Constant(3, m.n_nodes, 1.0), ref), 1e-12);
      }
    });
  }
}

TEST(OffsetRuns, GapsDuplicatesAndMixedClassesStayExact) {
  // a lattice with every third x-row spring removed (inert gaps inside runs), one spring doubled
  // (the second copy cannot share the run's slot), a stiffer class on some z springs (runs are cut
  // by class) and a spring from a node to itself: runs take most springs, the rest goes to the
  // generic lists, and the forces still match the plain pass
  FaceModel m = test::spring_box(9, 4, 5);
  FaceModel edited = m;
  edited.spring_i.clear(), edited.spring_j.clear(), edited.spring_rest.clear();
  edited.spring_alpha.clear(), edited.spring_beta.clear(), edited.spring_knee.clear(), edited.spring_layer.clear();
  auto add = [&](Index k, Real stiffer) {
    edited.spring_i.push_back(m.spring_i[k]), edited.spring_j.push_back(m.spring_j[k]);
    edited.spring_rest.push_back(m.spring_rest[k]), edited.spring_layer.push_back(m.spring_layer[k]);
    edited.spring_alpha.push_back(stiffer * m.spring_alpha[k]), edited.spring_beta.push_back(stiffer * m.spring_beta[k]);
    edited.spring_knee.push_back(m.spring_knee[k]);
  };
  for (Index k = 0; k < m.n_springs; ++k) {
    const Index d = std::abs(m.spring_j[k] - m.spring_i[k]);
    if (d == 1 && m.spring_i[k] % 3 == 0) continue;
    add(k, d == 9 * 4 && m.spring_i[k] < 9 * 4 * 2 ? 3.0 : 1.0);  // the first two z layers
  }
  // a copy of the edited model's first spring, and a spring from node 7 to itself
  edited.spring_i.push_back(edited.spring_i[0]), edited.spring_j.push_back(edited.spring_j[0]);
  edited.spring_rest.push_back(edited.spring_rest[0]), edited.spring_layer.push_back(edited.spring_layer[0]);
  edited.spring_alpha.push_back(edited.spring_alpha[0]), edited.spring_beta.push_back(edited.spring_beta[0]);
  edited.spring_knee.push_back(edited.spring_knee[0]);
  edited.spring_i.push_back(7), edited.spring_j.push_back(7), edited.spring_rest.push_back(0.0);
  edited.spring_alpha.push_back(1.0), edited.spring_beta.push_back(1.0), edited.spring_knee.push_back(0.0);
  edited.spring_layer.push_back(SpringLayer::lattice);
  edited.n_springs = static_cast<Index>(edited.spring_i.size());
  ASSERT_EQ(count_springs(edited, edited.spring_i[0], edited.spring_j[0]), 2);
  build_force_layout(edited);
  const ForceLayout& L = edited.force_layout;
  EXPECT_GT(L.run_springs, edited.n_springs / 2);
  EXPECT_LT(L.run_springs, edited.n_springs);
  EXPECT_GT(L.fan_slots + L.spring_slots, 0);
  bool has_gap = false, two_classes = false;
  for (const ForceLayout::OffsetRun& r : L.runs) {
    for (Index s = 0; s < r.slots; ++s) has_gap |= !((L.run_on[(r.first_slot + s) / 8] >> ((r.first_slot + s) % 8)) & 1);
    two_classes |= r.cls != L.runs.front().cls;
  }
  EXPECT_TRUE(has_gap);
  EXPECT_TRUE(two_classes);
  expect_fast_springs_match_plain(edited, perturbed(edited, 0.2, 9));
}

TEST(OffsetRuns, NeedSeveralSpringsPerNodeSoTheFaceKeepsItsColumnsInTheFans) {
  // the default face numbers its layers in blocks, so its fascia -> bone columns would form a run
  // (d = the number of surface vertices), but with one spring per two nodes copied in and out the
  // run costs more than it saves: the face has none, the box lattice (7.5 per node) all
  const FaceModel& m = face().model;
  EXPECT_TRUE(m.force_layout.runs.empty());
  EXPECT_EQ(m.force_layout.run_springs, 0);
  Index kept = 0;  // the candidates: one column per surface vertex, i -> i + n_surface
  for (Index k = 0; k < m.n_springs; ++k)
    kept += m.spring_j[k] - m.spring_i[k] == m.n_surface && m.spring_layer[k] == SpringLayer::muscle;
  ASSERT_EQ(kept, m.n_surface);
  EXPECT_EQ(test::spring_box(5, 4, 4).force_layout.run_springs, test::spring_box(5, 4, 4).n_springs);
}

// static_forces of `m` at x (drive targets at the origin) against reference_static, on every
// instruction-set path
void expect_static_forces_match_reference(const FaceModel& m, const Matrix3X& x) {
  const Matrix3X target = Matrix3X::Zero(3, static_cast<Index>(m.drives.size()));
  const Matrix3X ref = reference_static(m, x, target);
  for_each_isa([&] {
    Matrix3X f(3, m.n_nodes);
    ForceBuffers b = make_force_buffers(m);
    static_forces(m, x.data(), target.data(), f.data(), b);
    EXPECT_LT(rel_diff(f, ref), 1e-12);
  });
}

TEST(FastForces, CellsWhoseSpringsDoNotShareTheirRolesClassGoToTheGenericLists) {
  // the cells keep one alpha, beta and knee ratio per spring role; a cell with a different spring
  // is left to the fans, plain list, tetrahedra and prisms, and the forces do not change
  FaceModel m = face().model;
  const Index cells_before = m.force_layout.cell_slots;
  for (Index k = 0; k < m.n_springs; k += 97) m.spring_alpha[k] *= 1.5, m.spring_beta[k] *= 1.5;
  build_force_layout(m);
  ASSERT_LT(m.force_layout.cell_slots, cells_before);
  ASSERT_GT(m.force_layout.tet_slots + m.force_layout.prism_slots, 0);
  expect_static_forces_match_reference(m, perturbed(m, 0.05, 5));
}

TEST(FastForces, EpidermisEdgesOfRestLengthZeroStayInTheGenericLists) {
  // a cell's edge slot of rest length 0 is inert (the kernels read no flag), so a real edge spring
  // of rest length 0 (a zero-length spring: force alpha |r|) must not be taken by a cell
  FaceModel m = face().model;
  auto generic_springs = [](const ForceLayout& L, Index n_nodes) {
    Index n = 0;
    for (Index q = 0; q < L.spring_slots; ++q) n += L.spring_oi[q] / 4 < static_cast<std::uint32_t>(n_nodes);
    for (Index q = 0; q < L.fan_slots; ++q) n += L.fan_oj[q] / 4 < static_cast<std::uint32_t>(n_nodes);
    return n;
  };
  const Index before = generic_springs(m.force_layout, m.n_nodes);
  Index zeroed = 0;
  for (Index k = 0; k < m.n_springs && zeroed < 12; k += 7)
    if (m.spring_layer[k] == SpringLayer::epidermis) m.spring_rest[k] = 0, m.spring_knee[k] = 0, ++zeroed;
  ASSERT_EQ(zeroed, 12);
  build_force_layout(m);
  EXPECT_EQ(generic_springs(m.force_layout, m.n_nodes), before + zeroed);
  expect_static_forces_match_reference(m, perturbed(m, 0.05, 9));
}

TEST(FastForces, FaceModelHasAForceLayoutCoveringEverything) {
  const FaceModel& m = face().model;
  ASSERT_TRUE(m.force_layout.matches(m));
  // the trilayer cells take all tetrahedra and prisms and most springs
  EXPECT_GT(m.force_layout.cell_slots, 0);
  EXPECT_LT(m.force_layout.spring_slots, m.n_springs);
}

TEST(FastForces, SpringsMatchThePlainPassOnTheFace) {
  const FaceModel& m = face().model;
  ForceBuffers b = make_force_buffers(m);
  for (unsigned seed : {1u, 2u, 3u}) {
    const Matrix3X x = perturbed(m, 0.05, seed);
    Matrix3X ref = Matrix3X::Zero(3, m.n_nodes);
    add_spring_forces(m, x.data(), ref.data());
    ASSERT_GT(ref.cwiseAbs().maxCoeff(), 0);
    for_each_isa([&] {
      Matrix3X f = Matrix3X::Zero(3, m.n_nodes);
      add_spring_forces_fast(m, x.data(), f.data(), b);
      EXPECT_LT(rel_diff(f, ref), 1e-12);
    });
  }
}

TEST(FastForces, SpringsMatchWithThePaperLawAndLargeStrains) {
  FaceModel m = face().model;  // the layout does not depend on the law
  m.spring_law = SpringLaw::paper;
  ForceBuffers b = make_force_buffers(m);
  const Matrix3X x = perturbed(m, 0.4, 7);  // many springs past their knee
  Matrix3X ref = Matrix3X::Zero(3, m.n_nodes);
  add_spring_forces(m, x.data(), ref.data());
  for_each_isa([&] {
    Matrix3X f = Matrix3X::Zero(3, m.n_nodes);
    add_spring_forces_fast(m, x.data(), f.data(), b);
    EXPECT_LT(rel_diff(f, ref), 1e-12);
  });
}

TEST(FastForces, FastSpringsAddToWhatIsThere) {
  const FaceModel& m = face().model;
  ForceBuffers b = make_force_buffers(m);
  const Matrix3X x = perturbed(m, 0.05, 11);
  const Matrix3X start = perturbed(m, 1.0, 12) - m.node_rest;
  Matrix3X ref = start, f = start;
  add_spring_forces(m, x.data(), ref.data());
  add_spring_forces_fast(m, x.data(), f.data(), b);
  EXPECT_LT(rel_diff(f, ref), 1e-12);
}

TEST(FastForces, VolumeTermsMatchThePlainPassOnTheFace) {
  const FaceModel& m = face().model;
  ASSERT_TRUE(m.has_volume());
  ForceBuffers b = make_force_buffers(m);
  for (unsigned seed : {4u, 5u}) {
    const Matrix3X x = perturbed(m, 0.05, seed);
    Matrix3X ref = Matrix3X::Zero(3, m.n_nodes);
    add_volume_forces(m, x.data(), ref.data());
    ASSERT_GT(ref.cwiseAbs().maxCoeff(), 0);
    for_each_isa([&] {
      Matrix3X f = Matrix3X::Zero(3, m.n_nodes);
      add_volume_forces_fast(m, x.data(), f.data(), b);
      EXPECT_LT(rel_diff(f, ref), 1e-12);
    });
  }
}

TEST(FastForces, StaticForcesAndAccelerationMatchTheReferenceWithGravityAndDrives) {
  FaceModel m = face().model;
  m.gravity = Vec3(0.1, -0.98, 0.2);
  m.has_gravity = true;
  ASSERT_TRUE(m.has_drives());
  ForceBuffers b = make_force_buffers(m);
  const Matrix3X x = perturbed(m, 0.05, 21), v = perturbed(m, 0.3, 22) - m.node_rest;
  Matrix3X target(3, static_cast<Index>(m.drives.size()));
  for (std::size_t d = 0; d < m.drives.size(); ++d)
    target.col(static_cast<Index>(d)) = m.node_rest.col(m.drives[d].node) + Vec3(0.1, 0.05, -0.1);
  const Matrix3X ref = reference_static(m, x, target);
  Matrix3X a_ref(3, m.n_nodes);
  for (Index n = 0; n < m.n_nodes; ++n)
    a_ref.col(n) = m.node_inv_mass[n] * (ref.col(n) - m.node_damping[n] * v.col(n));
  for_each_isa([&] {
    Matrix3X f(3, m.n_nodes), f2(3, m.n_nodes), a(3, m.n_nodes);
    static_forces(m, x.data(), target.data(), f.data(), b);
    EXPECT_LT(rel_diff(f, ref), 1e-12);
    eval_acceleration(m, x.data(), v.data(), target.data(), f2.data(), b, a.data());
    EXPECT_LT(rel_diff(a, a_ref), 1e-12);
    EXPECT_LT(rel_diff(f2, ref), 1e-12);  // f_scratch holds the static force too
    for (Index n = 0; n < m.n_nodes; ++n) {
      if (m.node_inv_mass[n] == 0) {
        EXPECT_EQ(a.col(n), Vec3::Zero());
      }
    }
  });
}

TEST(FastForces, AreDeterministicCallToCallAndStepToStep) {
  const FaceModel& m = face().model;
  const Matrix3X x = perturbed(m, 0.05, 31);
  SimState s0 = make_rest_state(m);
  s0.x = x;
  for_each_isa([&] {
    ForceBuffers b1 = make_force_buffers(m), b2 = make_force_buffers(m);
    Matrix3X f1(3, m.n_nodes), f2(3, m.n_nodes), f3(3, m.n_nodes);
    static_forces(m, x.data(), s0.drive_target.data(), f1.data(), b1);
    static_forces(m, x.data(), s0.drive_target.data(), f2.data(), b1);  // reused buffers
    static_forces(m, x.data(), s0.drive_target.data(), f3.data(), b2);  // fresh buffers
    EXPECT_EQ(std::memcmp(f1.data(), f2.data(), sizeof(Real) * f1.size()), 0);
    EXPECT_EQ(std::memcmp(f1.data(), f3.data(), sizeof(Real) * f1.size()), 0);
    auto run = [&] {
      SimState s = s0;
      SimScratch scr = make_scratch(m);
      SimOptions opt;
      opt.integrator = Integrator::rk2_midpoint;
      for (int k = 0; k < 30; ++k) step(m, opt, s, scr);
      return s;
    };
    const SimState r1 = run(), r2 = run();
    EXPECT_EQ(std::memcmp(r1.x.data(), r2.x.data(), sizeof(Real) * r1.x.size()), 0);
    EXPECT_EQ(std::memcmp(r1.v.data(), r2.v.data(), sizeof(Real) * r1.v.size()), 0);
  });
}

TEST(FastForces, FastStepTracksTheReferenceForces) {
  // an RK2 run with the fast forces against one integrated with the plain loops stays together
  const FaceModel& m = face().model;
  SimState s = make_rest_state(m);
  s.x = perturbed(m, 0.02, 41);
  for (Index n = 0; n < m.n_nodes; ++n)
    if (m.node_inv_mass[n] == 0) s.x.col(n) = m.node_rest.col(n);
  SimState r = s;
  SimScratch scr = make_scratch(m);
  SimOptions opt;
  opt.integrator = Integrator::rk2_midpoint;
  const Real h = opt.dt;
  auto accel_ref = [&](const Matrix3X& x, const Matrix3X& v) {
    const Matrix3X f = reference_static(m, x, r.drive_target);
    Matrix3X a(3, m.n_nodes);
    for (Index n = 0; n < m.n_nodes; ++n) a.col(n) = m.node_inv_mass[n] * (f.col(n) - m.node_damping[n] * v.col(n));
    return a;
  };
  for (int k = 0; k < 20; ++k) {
    step(m, opt, s, scr);
    const Matrix3X a0 = accel_ref(r.x, r.v);
    const Matrix3X x1 = r.x + 0.5 * h * r.v, v1 = r.v + 0.5 * h * a0;
    const Matrix3X a1 = accel_ref(x1, v1);
    r.x += h * v1;
    r.v += h * a1;
  }
  EXPECT_LT((s.x - r.x).cwiseAbs().maxCoeff(), 1e-11 * m.size());
}

// a hand-built model with springs, tetrahedra and prisms that form no cells (generic kernels)
FaceModel loose_elements() {
  std::mt19937 rng(5);
  std::uniform_real_distribution<Real> u(0.0, 4.0);
  std::vector<Vec3> nodes;
  std::vector<bool> fixed;
  for (int k = 0; k < 61; ++k) {  // not a multiple of 4 or 8: the SIMD loops' tails run too
    nodes.emplace_back(u(rng), u(rng), u(rng));
    fixed.push_back(k % 7 == 0);
  }
  std::vector<std::pair<Index, Index>> springs;
  for (Index k = 0; k < 60; ++k) springs.emplace_back(k, (k * 17 + 5) % 61);
  FaceModel m = test::make_model(nodes, fixed, springs, {0.5, 3.0, 0.1, 0.0});
  auto add = [&](std::initializer_list<Index> ids, Real k) {
    VolumeElement e;
    e.n_nodes = static_cast<std::uint8_t>(ids.size());
    std::copy(ids.begin(), ids.end(), e.node.begin());
    e.stiffness = k;
    e.rest_volume = element_volume(e, m.node_rest.data());
    m.volumes.push_back(e);
  };
  for (Index k = 0; k + 6 < 61; k += 3) {
    add({k, k + 1, k + 2, k + 3}, 2.0);
    add({k + 1, k + 2, k + 3, k + 4, k + 5, k + 6}, 1.5);
  }
  return m;
}

TEST(FastForces, HandBuiltModelsFallBackUntilTheyGetALayout) {
  FaceModel m = loose_elements();
  EXPECT_FALSE(m.force_layout.matches(m));
  ForceBuffers b = make_force_buffers(m);
  const Matrix3X x = perturbed(m, 0.3, 51);
  Matrix3X ref = Matrix3X::Zero(3, m.n_nodes), f = ref;
  add_spring_forces(m, x.data(), ref.data());
  add_spring_forces_fast(m, x.data(), f.data(), b);  // no layout: the plain pass, exactly
  EXPECT_EQ(f, ref);
  // with a layout: every path, generic tetrahedron and prism kernels included
  build_force_layout(m);
  ASSERT_TRUE(m.force_layout.matches(m));
  EXPECT_EQ(m.force_layout.cell_slots, 0);
  EXPECT_GT(m.force_layout.tet_slots, 0);
  EXPECT_GT(m.force_layout.prism_slots, 0);
  Matrix3X vref = Matrix3X::Zero(3, m.n_nodes);
  add_volume_forces(m, x.data(), vref.data());
  const Matrix3X target(3, 0);
  const Matrix3X sref = reference_static(m, x, target);
  for (int round = 0; round < 2; ++round)  // twice: each call must leave its buffers clean
    for_each_isa([&] {
      Matrix3X fs = Matrix3X::Zero(3, m.n_nodes), fv = fs, st(3, m.n_nodes), a(3, m.n_nodes);
      add_spring_forces_fast(m, x.data(), fs.data(), b);
      add_volume_forces_fast(m, x.data(), fv.data(), b);
      static_forces(m, x.data(), target.data(), st.data(), b);
      eval_acceleration(m, x.data(), x.data(), target.data(), st.data(), b, a.data());
      EXPECT_LT(rel_diff(fs, ref), 1e-12);
      EXPECT_LT(rel_diff(fv, vref), 1e-12);
      EXPECT_LT(rel_diff(st, sref), 1e-12);
    });
  // a model edited after its layout was built falls back again
  m.volumes.pop_back();
  EXPECT_FALSE(m.force_layout.matches(m));
}

TEST(FastForces, BoxLatticeWithVolumeTermsMatches) {
  BoxLatticeSpec spec;
  spec.nx = 5, spec.ny = 4, spec.nz = 3;
  spec.springs = {2.0, 20.0, 0.05, 1.0};  // with volume terms (prisms, no cells)
  FaceModel m;
  ASSERT_TRUE(build_box_lattice(spec, m).ok);
  ASSERT_TRUE(m.force_layout.matches(m));
  ForceBuffers b = make_force_buffers(m);
  const Matrix3X x = perturbed(m, 0.2, 61);
  const Matrix3X target(3, 0);
  const Matrix3X ref = reference_static(m, x, target);
  for_each_isa([&] {
    Matrix3X f(3, m.n_nodes);
    static_forces(m, x.data(), target.data(), f.data(), b);
    EXPECT_LT(rel_diff(f, ref), 1e-12);
  });
}

}  // namespace
}  // namespace physface
