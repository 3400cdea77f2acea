// The trilayer lattice (§5.1, Fig. 3), the Fig. 2 box and the built-in scenes.
#include <gtest/gtest.h>

#include <set>

#include <algorithm>
#include <array>

#include "physface/app/session.h"
#include "physface/sim/forces.h"
#include "physface/sim/step.h"

namespace physface {
namespace {

TEST(BoxLattice, SettlesUnderGravityMirrorSymmetrically) {
  World w;
  ASSERT_TRUE(load_world("lattice", {}, &w).ok);
  SimState s = make_rest_state(w.model);
  SimScratch scr = make_scratch(w.model);
  const auto sum = run_to_equilibrium(w.model, w.scene.sim, w.scene.equilibrium, w.scene.watchdog, s, scr);
  ASSERT_TRUE(sum.usable()) << sum.message;
  const auto& m = w.model;
  // it sags: the centre node of the top layer moves down
  Real sag = 0;
  for (Index n = 0; n < m.n_nodes; ++n) sag = std::min(sag, s.x(1, n) - m.node_rest(1, n));
  EXPECT_LT(sag, -0.05);
  // mirror x -> -x and z -> -z map the settled lattice onto itself
  for (Index n = 0; n < m.n_nodes; ++n) {
    const Vec3 r = m.node_rest.col(n);
    for (int axis : {0, 2}) {
      Vec3 mr = r;
      mr[axis] = -mr[axis];
      Index mirror = -1;
      for (Index k = 0; k < m.n_nodes; ++k)
        if ((m.node_rest.col(k) - mr).norm() < 1e-9) mirror = k;
      ASSERT_GE(mirror, 0);
      Vec3 p = s.x.col(n);
      p[axis] = -p[axis];
      EXPECT_NEAR((p - s.x.col(mirror)).norm(), 0, 1e-6) << "node " << n << " axis " << axis;
    }
  }
}

TEST(Scenes, RestStateIsAnEquilibriumWithoutLoads) {
  for (const char* scene : {"face", "patch", "lattice"}) {
    World w;
    ASSERT_TRUE(load_world(scene, {"lattice.gravity=[0.0, 0.0, 0.0]"}, &w).ok) << scene;
    SimState s = make_rest_state(w.model);
    SimScratch scr = make_scratch(w.model);
    const Residual r = residual(w.model, s, scr);
    EXPECT_LT(r.max_force, 1e-12) << scene;
  }
}

TEST(FaceLattice, HasThreeLayersNearThePapersSizeAndKeepsLandmarkIds) {
  World w;
  ASSERT_TRUE(load_world("face", {}, &w).ok);
  const auto& m = w.model;
  EXPECT_EQ(m.n_surface, 468);
  EXPECT_EQ(m.surface.n_triangles(), 852);
  // the paper: 960 polygons, about 6,500 springs; ours has cross-struts both ways (mirror symmetry).
  // Per layer, from the surface's V vertices, E edges and F triangles: the epidermis has a spring per
  // edge, the dermis and the subcutaneous layer three per triangle (its dermis node to the three
  // vertices, and to the three fascia nodes under them), the muscle layer one per vertex (fascia to
  // bone) and two cross-struts per edge: 3E + 6F + V = 9,546
  std::set<std::pair<Index, Index>> edges;
  for (Index t = 0; t < m.surface.n_triangles(); ++t)
    for (int a = 0; a < 3; ++a) {
      const Index i = m.surface.triangles(a, t), j = m.surface.triangles((a + 1) % 3, t);
      edges.insert({std::min(i, j), std::max(i, j)});
    }
  const Index V = m.n_surface, E = static_cast<Index>(edges.size()), F = m.surface.n_triangles();
  int per_spring_layer[kNumSpringLayers] = {};
  for (Index k = 0; k < m.n_springs; ++k) ++per_spring_layer[static_cast<int>(m.spring_layer[k])];
  EXPECT_EQ(per_spring_layer[static_cast<int>(SpringLayer::epidermis)], E);
  EXPECT_EQ(per_spring_layer[static_cast<int>(SpringLayer::dermis)], 3 * F);
  EXPECT_EQ(per_spring_layer[static_cast<int>(SpringLayer::subcutaneous)], 3 * F);
  EXPECT_EQ(per_spring_layer[static_cast<int>(SpringLayer::muscle)], V + 2 * E);
  EXPECT_EQ(m.n_springs, 9546);
  int per_layer[kNumNodeLayers] = {};
  for (Index n = 0; n < m.n_nodes; ++n) ++per_layer[static_cast<int>(m.node_layer[n])];
  EXPECT_EQ(per_layer[static_cast<int>(NodeLayer::epidermis)], 468);
  EXPECT_EQ(per_layer[static_cast<int>(NodeLayer::dermis)], 852);
  EXPECT_EQ(per_layer[static_cast<int>(NodeLayer::fascia)], 468);
  EXPECT_EQ(per_layer[static_cast<int>(NodeLayer::bone)], 468);
  // landmark ids are the file's vertex order: 4 is the nose tip (largest z), 61/291 the mouth corners
  Index front = 0;
  for (Index v = 0; v < m.n_surface; ++v)
    if (m.surface.vertices(2, v) > m.surface.vertices(2, front)) front = v;
  EXPECT_EQ(front, 4);
  EXPECT_NEAR(m.surface.vertices(0, 61), -m.surface.vertices(0, 291), 1e-6);
  EXPECT_LT(m.surface.vertices(0, 61), -2.0);
  // every element is right side out at rest: one sign per element type (tetrahedra list the
  // outward-facing skin triangle first, prisms are measured with outward faces)
  for (const auto& e : m.volumes) {
    if (e.n_nodes == 4) {
      EXPECT_LT(e.rest_volume, 0.0);
    } else {
      EXPECT_GT(e.rest_volume, 0.0);
    }
  }
  // bone nodes lie under the skin, fixed
  for (Index v = 0; v < m.n_surface; ++v) {
    const Index b = m.vertex_bone[v];
    ASSERT_GE(b, 0);
    EXPECT_EQ(m.node_inv_mass[b], 0.0);
  }
}

TEST(FaceLattice, IsMirrorSymmetricLikeTheMesh) {
  World w;
  ASSERT_TRUE(load_world("face", {}, &w).ok);
  const auto& m = w.model;
  // every node has a mirror partner x -> -x
  for (Index n = 0; n < m.n_nodes; ++n) {
    Vec3 p = m.node_rest.col(n);
    p.x() = -p.x();
    Real best = 1e9;
    for (Index k = 0; k < m.n_nodes; ++k) best = std::min(best, (m.node_rest.col(k) - p).norm());
    ASSERT_LT(best, 1e-6) << "node " << n;
  }
}

TEST(Patch, HasAboutTheFigure4SpringCount) {
  World w;
  ASSERT_TRUE(load_world("patch", {}, &w).ok);
  EXPECT_NEAR(w.model.n_springs, 1802, 100);
}

TEST(Subdivision, KeepsOriginalVerticesFirstAndQuadruplesTriangles) {
  World w;
  ASSERT_TRUE(load_world("face", {}, &w).ok);
  const TriMesh fine = subdivide_midpoint(w.model.surface);
  EXPECT_EQ(fine.n_triangles(), 4 * w.model.surface.n_triangles());
  EXPECT_EQ(fine.vertices.leftCols(468), w.model.surface.vertices);
}

TEST(Subdivision, LocalityReorderIsARenumberingThatKeepsTheInputVerticesAndSplitsAtTheMedianX) {
  World w;
  ASSERT_TRUE(load_world("face", {}, &w).ok);
  const TriMesh fine = subdivide_midpoint(subdivide_midpoint(w.model.surface));
  const Index keep = w.model.surface.n_vertices();
  const TriMesh re = reorder_for_locality(fine, keep);
  ASSERT_EQ(re.n_vertices(), fine.n_vertices());
  ASSERT_EQ(re.n_triangles(), fine.n_triangles());
  EXPECT_EQ(re.vertices.leftCols(keep), fine.vertices.leftCols(keep));  // landmark ids keep their meaning
  // a permutation of the vertices, and the same triangles (as sets of corner positions)
  auto key = [](const Vec3& p) { return std::array<Real, 3>{p.x(), p.y(), p.z()}; };
  std::vector<std::array<Real, 3>> a, b;
  for (Index v = 0; v < fine.n_vertices(); ++v) a.push_back(key(fine.vertices.col(v))), b.push_back(key(re.vertices.col(v)));
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  EXPECT_EQ(a, b);
  auto tris = [&](const TriMesh& m) {
    std::vector<std::array<std::array<Real, 3>, 3>> t;
    for (Index k = 0; k < m.n_triangles(); ++k) {
      std::array<std::array<Real, 3>, 3> c{key(m.vertices.col(m.triangles(0, k))), key(m.vertices.col(m.triangles(1, k))),
                                           key(m.vertices.col(m.triangles(2, k)))};
      std::rotate(c.begin(), std::min_element(c.begin(), c.end()), c.end());  // same winding, first corner smallest
      t.push_back(c);
    }
    std::sort(t.begin(), t.end());
    return t;
  };
  EXPECT_EQ(tris(fine), tris(re));
  // the reordered vertices: those below the median x first (one switch), each side Morton-local
  Index switches = 0;
  std::vector<Real> xs;
  for (Index v = keep; v < re.n_vertices(); ++v) xs.push_back(re.vertices(0, v));
  std::vector<Real> sorted = xs;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const Real mid = sorted[sorted.size() / 2];
  for (std::size_t k = 1; k < xs.size(); ++k) switches += (xs[k] >= mid) != (xs[k - 1] >= mid);
  EXPECT_EQ(switches, 1);
  // neighbours in memory are neighbours on the face: median distance between consecutive vertices
  // well under a tenth of the median over random pairs
  std::vector<Real> step, random;
  for (Index v = keep + 1; v < re.n_vertices(); ++v) {
    step.push_back((re.vertices.col(v) - re.vertices.col(v - 1)).norm());
    random.push_back((re.vertices.col(v) - re.vertices.col(keep + (v * 7919) % (re.n_vertices() - keep))).norm());
  }
  std::nth_element(step.begin(), step.begin() + step.size() / 2, step.end());
  std::nth_element(random.begin(), random.begin() + random.size() / 2, random.end());
  EXPECT_LT(step[step.size() / 2], 0.1 * random[random.size() / 2]);
}

TEST(Subdivision, RecordsEachNewVertexsEdgeThroughTheLocalityReorder) {
  World w;
  ASSERT_TRUE(load_world("face", {}, &w).ok);
  const Index n_input = w.model.surface.n_vertices();
  const TriMesh fine = reorder_for_locality(subdivide_midpoint(subdivide_midpoint(w.model.surface)), n_input);
  ASSERT_EQ(static_cast<Index>(fine.midpoint_of.size()), fine.n_vertices());
  Index made = 0;
  for (Index v = 0; v < fine.n_vertices(); ++v) {
    const auto [a, b] = fine.midpoint_of[v];
    if (v < n_input) {
      EXPECT_EQ(a, -1) << v;
      continue;
    }
    ASSERT_GE(a, 0) << v;
    ASSERT_GE(b, 0) << v;
    EXPECT_EQ(fine.vertices.col(v), 0.5 * (fine.vertices.col(a) + fine.vertices.col(b))) << v;
    ++made;
  }
  EXPECT_EQ(made, fine.n_vertices() - n_input);
}

TEST(RefinedFace, StandsForTheSameTissueWith4xStifferSkinAndVolumeTermsPerLevelAndAQuarterOfTheStep) {
  // docs/model.md, "Refined faces": the epidermis springs and the volume weights 4x per level, the
  // per-node constants (mass, damping, springs across the layers) unchanged, dt a quarter per level
  LatticeSpec in;
  in.epidermis = {0.8, 1.2, 0.1, 0.5};
  in.dermis.volume = 5.0;
  const LatticeSpec two = refined_lattice_spec(in, 2);
  EXPECT_DOUBLE_EQ(two.epidermis.alpha, 16 * 0.8);
  EXPECT_DOUBLE_EQ(two.epidermis.beta, 16 * 1.2);
  EXPECT_DOUBLE_EQ(two.epidermis.strain_knee, 0.1);  // a ratio of the rest length
  EXPECT_DOUBLE_EQ(two.epidermis.volume, 16 * 0.5);
  EXPECT_DOUBLE_EQ(two.dermis.volume, 16 * 5.0);
  EXPECT_DOUBLE_EQ(two.subcutaneous.volume, 16 * in.subcutaneous.volume);
  for (auto [a, b] : {std::pair{two.dermis, in.dermis}, {two.subcutaneous, in.subcutaneous}, {two.muscle, in.muscle}}) {
    EXPECT_EQ(a.alpha, b.alpha);
    EXPECT_EQ(a.beta, b.beta);
  }
  EXPECT_EQ(two.node_mass, in.node_mass);
  EXPECT_EQ(two.damping, in.damping);
  const LatticeSpec zero = refined_lattice_spec(in, 0);
  EXPECT_EQ(zero.epidermis.alpha, in.epidermis.alpha);
  EXPECT_EQ(zero.dermis.volume, in.dermis.volume);

  World coarse, fine;
  ASSERT_TRUE(load_world("face", {}, &coarse).ok);
  ASSERT_TRUE(load_world("face", {"scene.refine=1"}, &fine).ok);
  EXPECT_DOUBLE_EQ(fine.scene.sim.dt, coarse.scene.sim.dt / 4);
  EXPECT_EQ(fine.scene.sim.substeps, 4);
  EXPECT_EQ(coarse.scene.sim.substeps, 1);
  auto stiffness = [](const FaceModel& m, SpringLayer layer) {
    for (Index k = 0; k < m.n_springs; ++k)
      if (m.spring_layer[k] == layer) return m.spring_alpha[k];
    return Real(0);
  };
  EXPECT_DOUBLE_EQ(stiffness(fine.model, SpringLayer::epidermis), 4 * stiffness(coarse.model, SpringLayer::epidermis));
  for (SpringLayer layer : {SpringLayer::dermis, SpringLayer::subcutaneous, SpringLayer::muscle})
    EXPECT_DOUBLE_EQ(stiffness(fine.model, layer), stiffness(coarse.model, layer));
  auto weight = [](const FaceModel& m, int nodes) {
    for (const VolumeElement& e : m.volumes)
      if (e.n_nodes == nodes) return e.stiffness;
    return Real(0);
  };
  EXPECT_DOUBLE_EQ(weight(fine.model, 4), 4 * weight(coarse.model, 4));
  EXPECT_DOUBLE_EQ(weight(fine.model, 6), 4 * weight(coarse.model, 6));
  EXPECT_EQ(fine.model.node_mass[0], coarse.model.node_mass[0]);
}

TEST(RefinedFace, ItsLatticeIsASubdivisionOfTheInputsLattice) {
  // the refined face's fascia and bone nodes: the input lattice's under the input's vertices, the
  // midpoint of the two parents' under each new vertex; no column thinner than the input's
  World coarse, fine;
  ASSERT_TRUE(load_world("face", {}, &coarse).ok);
  ASSERT_TRUE(load_world("face", {"scene.refine=1"}, &fine).ok);
  const FaceModel &c = coarse.model, &f = fine.model;
  auto fascia = [](const FaceModel& m, Index v) { return m.node_rest.col(m.n_surface + m.surface.n_triangles() + v); };
  auto bone = [](const FaceModel& m, Index v) { return m.node_rest.col(2 * m.n_surface + m.surface.n_triangles() + v); };
  for (Index v = 0; v < c.n_surface; ++v) {
    EXPECT_LT((fascia(f, v) - fascia(c, v)).norm(), 1e-12) << v;
    EXPECT_LT((bone(f, v) - bone(c, v)).norm(), 1e-12) << v;
  }
  for (Index v = c.n_surface; v < f.n_surface; ++v) {
    const auto [a, b] = f.surface.midpoint_of[v];
    EXPECT_LT((fascia(f, v) - 0.5 * (fascia(f, a) + fascia(f, b))).norm(), 1e-12) << v;
    EXPECT_LT((bone(f, v) - 0.5 * (bone(f, a) + bone(f, b))).norm(), 1e-12) << v;
  }
  EXPECT_EQ(fine.warnings, coarse.warnings);  // the input's thinned columns only, none added
  // every prism keeps a fair share of the mean volume (the fine normals had left slivers of 0.2%)
  auto smallest = [](const FaceModel& m) {
    Real mean = 0, low = 1e300;
    int n = 0;
    for (const VolumeElement& e : m.volumes)
      if (e.n_nodes == 6) mean += std::abs(e.rest_volume), low = std::min(low, std::abs(e.rest_volume)), ++n;
    return low / (mean / n);
  };
  EXPECT_GT(smallest(f), 0.5 * smallest(c));
}

}  // namespace
}  // namespace physface
