// The trilayer lattice (§5.1, Fig. 3), the Fig. 2 box and the built-in scenes.
#include <gtest/gtest.h>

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
  // the paper: 960 polygons, about 6,500 springs; ours has cross-struts both ways (mirror symmetry)
  EXPECT_GT(m.n_springs, 6000);
  EXPECT_LT(m.n_springs, 11000);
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

}  // namespace
}  // namespace physface
