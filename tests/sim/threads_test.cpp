// Parallel force evaluation: the two-part layout of large models gives the same forces as the plain
// loops, and 1 and 2 threads give bit-identical states, run after run.
#include <gtest/gtest.h>

#include <malloc.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>

#include "physface/app/session.h"
#include "physface/sim/forces.h"
#include "physface/sim/step.h"
#include "support/fixtures.h"

// operator new counts its calls (this replacement serves the whole test binary). Every form is
// replaced, so that each allocation and its release go through malloc and free: with only the
// plain forms, a nothrow or array new (std::stable_sort's buffer) came from the library and went
// back through our delete, which AddressSanitizer reports as an alloc-dealloc mismatch.
namespace {
std::atomic<long> g_news{0};
void* counted_malloc(std::size_t n) noexcept {
  g_news.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
void* counted_aligned(std::size_t n, std::align_val_t a) noexcept {
  g_news.fetch_add(1, std::memory_order_relaxed);
  const std::size_t al = static_cast<std::size_t>(a);
  return std::aligned_alloc(al, (std::max<std::size_t>(n, 1) + al - 1) / al * al);
}
}  // namespace
void* operator new(std::size_t n) {
  if (void* p = counted_malloc(n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  if (void* p = counted_malloc(n)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return counted_malloc(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return counted_malloc(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  if (void* p = counted_aligned(n, a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) {
  if (void* p = counted_aligned(n, a)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept { return counted_aligned(n, a); }
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept { return counted_aligned(n, a); }
// GCC (-O1, inlining gtest's `new TestClass` and this delete into one function) warns that free()
// releases what operator new returned; here both are ours and go through malloc and free.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace physface {
namespace {

// the default face refined once: above the parallel threshold, with cells, volume terms and drives
const World& refined_face() {
  static World* w = [] {
    auto* world = new World;
    const Status s = load_world("face", {"scene.refine=1"}, world);
    EXPECT_TRUE(s.ok) << s.message;
    return world;
  }();
  return *w;
}

// a box lattice (springs only, fans and plain lists) above the threshold
FaceModel big_lattice() { return test::spring_box(24, 10, 24); }

SimState start(const FaceModel& m, const MuscleRig* rig) {
  SimState s = make_rest_state(m);
  for (Index n : m.mobile_nodes) s.x.col(n) += 0.02 * Vec3(std::sin(1.0 + n), std::cos(1.3 * n), std::sin(0.7 * n));
  if (rig) {
    Controls c;
    c.contraction.assign(rig->n_muscles(), 0.7);
    c.jaw_deg = 5;
    apply_controls(m, *rig, c, s);
  }
  return s;
}

SimState run(const FaceModel& m, const MuscleRig* rig, int threads, int steps, Real dt = SimOptions{}.dt) {
  SimOptions opt;
  opt.threads = threads;
  opt.dt = dt;
  SimState s = start(m, rig);
  SimScratch scr = make_scratch(m);
  for (int k = 0; k < steps; ++k) step(m, opt, s, scr);
  return s;
}

bool identical(const SimState& a, const SimState& b) {
  return std::memcmp(a.x.data(), b.x.data(), sizeof(Real) * a.x.size()) == 0 &&
         std::memcmp(a.v.data(), b.v.data(), sizeof(Real) * a.v.size()) == 0;
}

TEST(Threads, LargeModelsGetTheTwoPartLayoutSmallOnesDoNot) {
  const World& w = refined_face();
  ASSERT_GE(w.model.n_springs, ForceLayout::kParallelMinSprings);
  ASSERT_EQ(w.model.force_layout.parts.size(), 3u);
  // most terms lie inside a half: the cut is small
  const auto& p = w.model.force_layout.parts;
  EXPECT_LT(9 * p[2].cell_slots + p[2].fan_slots + p[2].spring_slots, w.model.n_springs / 20);
  EXPECT_LT(2 * p[2].cell_slots + p[2].tet_slots + p[2].prism_slots, static_cast<Index>(w.model.volumes.size()) / 10);
  EXPECT_GT(p[0].cell_slots, 0);
  EXPECT_GT(p[1].cell_slots, 0);
  World small;
  ASSERT_TRUE(load_world("face", {}, &small).ok);
  EXPECT_TRUE(small.model.force_layout.parts.empty());
}

TEST(Threads, PartitionedForcesMatchThePlainLoops) {
  const World& w = refined_face();
  const FaceModel& m = w.model;
  SimState s = start(m, &w.rig);
  // the lids pressed into the eyeballs and past each other: every contact term at work, in both halves
  ASSERT_TRUE(m.has_eye_contact());
  for (std::size_t c = 0; c < m.contact_nodes.size(); ++c) {
    const Eyeball& ball = m.contact_ball[m.contact_node_ball[c]];
    const Index n = m.contact_nodes[c];
    s.x.col(n) = ball.centre + 0.97 * ball.radius * (s.x.col(n) - ball.centre).normalized();
  }
  for (std::size_t p = 0; p < m.lid_pairs.size(); ++p) s.x.col(m.lid_pairs[p][0]) -= 0.1 * m.lid_pair_dir[p];
  ASSERT_GT(contact_energy(m, s.x.data()), 0.0);
  Matrix3X plain = Matrix3X::Zero(3, m.n_nodes), fast(3, m.n_nodes);
  add_spring_forces(m, s.x.data(), plain.data());
  add_volume_forces(m, s.x.data(), plain.data());
  add_drive_forces(m, s.x.data(), s.drive_target.data(), plain.data());
  add_contact_forces(m, s.x.data(), plain.data());
  for (int threads : {1, 2}) {
    ForceBuffers b = make_force_buffers(m);
    b.threads = threads;
    static_forces(m, s.x.data(), s.drive_target.data(), fast.data(), b);
    EXPECT_LT((plain - fast).cwiseAbs().maxCoeff(), 1e-11 * (1 + plain.cwiseAbs().maxCoeff())) << threads;
    // the buffers are left clean (all zero, sinks included) for the next call
    for (Real f : b.f4) ASSERT_EQ(f, 0.0);
  }
}

TEST(Threads, TheCutKeepsEachHalfContiguousInMemory) {
  // the box lattice's ids run x fastest: cut in z, each half is one run of ids
  const FaceModel lattice = big_lattice();
  EXPECT_EQ(lattice.force_layout.half_nodes[0].size(), 2u);
  EXPECT_EQ(lattice.force_layout.half_nodes[1].size(), 2u);
  // the refined face (renumbered by side): the input mesh's 468 vertices per layer stay where
  // they were, the rest is in few runs
  const FaceModel& face = refined_face().model;
  const auto runs = face.force_layout.half_nodes[0].size() / 2 + face.force_layout.half_nodes[1].size() / 2;
  EXPECT_LT(static_cast<Index>(runs), face.n_nodes / 10);
  // (that the output pass's blocks cover every node once, in whole blocks of four: below)
}

TEST(Threads, LateBlocksHoldEveryNodeOfTheCutAndEachHalfAddsItsDrives) {
  // "early" blocks are output from their half's accumulator alone: early and late split each
  // half's blocks, every node of a cut term and every block with nodes of both halves is late
  // (the drives are added by each half's own task)
  const FaceModel& face = refined_face().model;
  const ForceLayout& L = face.force_layout;
  std::vector<int> late(static_cast<std::size_t>(face.n_nodes), 0), cover(late.size(), 0);
  for (int h = 0; h < 2; ++h) {
    for (const auto* runs : {&L.half_early[h], &L.half_late[h]})
      for (std::size_t r = 0; r < runs->size(); r += 2) {
        EXPECT_EQ((*runs)[r] % 4, 0);
        for (Index v = (*runs)[r]; v < (*runs)[r + 1]; ++v) ++cover[v], late[v] = runs == &L.half_late[h];
      }
  }
  EXPECT_EQ(std::count(cover.begin(), cover.end(), 1), face.n_nodes);
  // the cut's terms, from the model: a spring or element with nodes in both halves
  std::vector<int> half(late.size(), -1);
  for (int h = 0; h < 2; ++h)
    for (std::size_t r = 0; r < L.half_nodes[h].size(); r += 2)
      for (Index v = L.half_nodes[h][r]; v < L.half_nodes[h][r + 1]; ++v) half[v] = h;
  Index cut_terms = 0;
  for (Index k = 0; k < face.n_springs; ++k)
    if (half[face.spring_i[k]] != half[face.spring_j[k]]) {
      ++cut_terms;
      EXPECT_TRUE(late[face.spring_i[k]] && late[face.spring_j[k]]) << k;
    }
  EXPECT_GT(cut_terms, 0);
  for (Index v = 0; v < face.n_nodes; ++v)
    if (half[v] != half[v / 4 * 4]) {
      EXPECT_TRUE(late[v] && late[v / 4 * 4]) << v;
    }
  const auto n_late = std::count(late.begin(), late.end(), 1);
  EXPECT_LT(n_late, face.n_nodes / 5);  // most blocks read one accumulator
  // drives are attached after the layout: each half's task adds the drives on its own nodes
  ASSERT_TRUE(face.has_drives());
  const SimState s = start(face, &refined_face().rig);
  ForceBuffers b = make_force_buffers(face);
  b.threads = 2;
  Matrix3X f(3, face.n_nodes);
  static_forces(face, s.x.data(), s.drive_target.data(), f.data(), b);
  std::vector<int> listed(face.drives.size(), 0);
  for (int h = 0; h < 2; ++h)
    for (std::uint32_t d : b.half_drives[h]) {
      ++listed[d];
      EXPECT_EQ(half[face.drives[d].node], h) << d;
    }
  EXPECT_EQ(std::count(listed.begin(), listed.end(), 1), static_cast<long>(face.drives.size()));
}

TEST(Threads, FusedPartitionedRk2TracksAnRk2OnThePlainLoops) {
  // the partitioned step fuses the midpoint update into the force passes (the midpoint positions
  // go straight into the force input buffer); it must still be the paper's RK2 midpoint
  const World& w = refined_face();
  const FaceModel& m = w.model;
  const SimState s0 = start(m, &w.rig);
  const Real h = w.scene.sim.dt;  // the refined face's step (a quarter of the scene's sim.dt)
  auto accel_plain = [&](const Matrix3X& x, const Matrix3X& v) {
    Matrix3X f = Matrix3X::Zero(3, m.n_nodes);
    add_spring_forces(m, x.data(), f.data());
    add_volume_forces(m, x.data(), f.data());
    add_drive_forces(m, x.data(), s0.drive_target.data(), f.data());
    Matrix3X a(3, m.n_nodes);
    for (Index n = 0; n < m.n_nodes; ++n) a.col(n) = m.node_inv_mass[n] * (f.col(n) - m.node_damping[n] * v.col(n));
    return a;
  };
  SimState r = s0;
  for (int k = 0; k < 10; ++k) {
    const Matrix3X a0 = accel_plain(r.x, r.v);
    const Matrix3X x1 = r.x + 0.5 * h * r.v, v1 = r.v + 0.5 * h * a0;
    const Matrix3X a1 = accel_plain(x1, v1);
    r.x += h * v1;
    r.v += h * a1;
  }
  ASSERT_FALSE(m.has_gravity);  // (accel_plain leaves gravity out)
  for (int threads : {1, 2}) {
    const SimState s = run(m, &w.rig, threads, 10, h);
    EXPECT_LT((s.x - r.x).cwiseAbs().maxCoeff(), 1e-11 * m.size()) << threads;
    EXPECT_LT((s.v - r.v).cwiseAbs().maxCoeff(), 1e-9 * m.size()) << threads;
  }
}

TEST(Threads, OneAndTwoThreadsGiveBitIdenticalStatesOnTheRefinedFace) {
  const World& w = refined_face();
  const Real dt = w.scene.sim.dt;
  const SimState one = run(w.model, &w.rig, 1, 30, dt);
  const SimState two = run(w.model, &w.rig, 2, 30, dt);
  const SimState again = run(w.model, &w.rig, 2, 30, dt);
  ASSERT_TRUE(one.x.allFinite());
  EXPECT_GT((one.x - start(w.model, &w.rig).x).norm(), 0);  // it moved
  EXPECT_TRUE(identical(one, two));
  EXPECT_TRUE(identical(two, again));
}

TEST(Threads, OneAndTwoThreadsGiveBitIdenticalStatesOnABigLattice) {
  const FaceModel m = big_lattice();
  ASSERT_GE(m.n_springs, ForceLayout::kParallelMinSprings);
  ASSERT_FALSE(m.force_layout.parts.empty());
  const SimState one = run(m, nullptr, 1, 40);
  const SimState two = run(m, nullptr, 2, 40);
  EXPECT_TRUE(identical(one, two));
  EXPECT_TRUE(identical(two, run(m, nullptr, 2, 40)));
}

// the same model with the cell kernel's prefetching switched on everywhere
FaceModel with_cell_prefetch(FaceModel m) {
  m.force_layout.prefetch_cells = true;
  for (ForceLayout& part : m.force_layout.parts) part.prefetch_cells = true;
  return m;
}

TEST(Prefetch, IsOnForModelsBeyondTheL2AndChangesNoBitOnOneOrTwoThreads) {
  const World& w = refined_face();
  EXPECT_LT(w.model.n_nodes, ForceLayout::kPrefetchMinNodes);
  EXPECT_FALSE(w.model.force_layout.prefetch_cells);
  for (const ForceLayout& part : w.model.force_layout.parts) EXPECT_FALSE(part.prefetch_cells);
  const FaceModel big = test::spring_box(41, 41, 40);  // 67,240 nodes
  ASSERT_GE(big.n_nodes, ForceLayout::kPrefetchMinNodes);
  ASSERT_FALSE(big.force_layout.parts.empty());
  for (const ForceLayout& part : big.force_layout.parts) EXPECT_TRUE(part.prefetch_cells);
  // the partitioned face (cells in both halves and the cut) on one and two threads
  const FaceModel fetched = with_cell_prefetch(w.model);
  const Real dt = w.scene.sim.dt;
  const SimState plain = run(w.model, &w.rig, 1, 20, dt);
  EXPECT_TRUE(identical(plain, run(fetched, &w.rig, 1, 20, dt)));
  EXPECT_TRUE(identical(plain, run(fetched, &w.rig, 2, 20, dt)));
  // and the default face's single layout
  World small;
  ASSERT_TRUE(load_world("face", {}, &small).ok);
  ASSERT_TRUE(small.model.force_layout.parts.empty());
  ASSERT_GT(small.model.force_layout.cell_slots, 0);
  EXPECT_TRUE(identical(run(small.model, &small.rig, 1, 20), run(with_cell_prefetch(small.model), &small.rig, 1, 20)));
}

TEST(Threads, ParallelStepsDoNotAllocate) {
  const World& w = refined_face();
  SimOptions opt = w.scene.sim;
  opt.threads = 2;
  SimState s = start(w.model, &w.rig);
  SimScratch scr = make_scratch(w.model);
  for (int k = 0; k < 3; ++k) step(w.model, opt, s, scr);  // the thread team starts
  const long news = g_news.load();
  const std::size_t heap = mallinfo2().uordblks;
  for (int k = 0; k < 20; ++k) step(w.model, opt, s, scr);
  EXPECT_EQ(g_news.load(), news);
  EXPECT_EQ(mallinfo2().uordblks, heap);
}

TEST(Threads, ThreadCountOutsideItsRangeIsRejected) {
  World w;
  const Status zero = load_world("patch", {"sim.threads=0"}, &w);
  EXPECT_FALSE(zero.ok);
  EXPECT_NE(zero.message.find("threads"), std::string::npos) << zero.message;
  EXPECT_FALSE(load_world("patch", {"sim.threads=65"}, &w).ok);
  EXPECT_TRUE(load_world("patch", {"sim.threads=2"}, &w).ok);
  EXPECT_EQ(w.scene.sim.threads, 2);
  SimOptions o;
  o.threads = 0;
  std::string why;
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_NE(why.find("threads"), std::string::npos);
}

}  // namespace
}  // namespace physface
