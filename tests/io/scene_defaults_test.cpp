// One source of defaults (issue 21): the table in docs/scenes.md, loaded as a scene, is exactly what
// a scene that sets nothing gets, so the C++ defaults are the documented ones.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "physface/io/scene_io.h"

namespace physface {
namespace {

namespace fs = std::filesystem;

std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// the first ```toml block of docs/scenes.md, its relative asset paths made absolute
std::string documented_scene() {
  const std::string doc = read_all(std::string(PHYSFACE_SOURCE_DIR) + "/docs/scenes.md");
  const std::string open = "```toml\n";
  const auto a = doc.find(open);
  const auto b = doc.find("```", a + open.size());
  EXPECT_NE(a, std::string::npos);
  EXPECT_NE(b, std::string::npos);
  std::string block = doc.substr(a + open.size(), b - a - open.size());
  for (std::size_t at = 0; (at = block.find("\"../", at)) != std::string::npos;)
    block.replace(at, 4, std::string("\"") + PHYSFACE_ASSET_DIR + "/");
  return block;
}

SceneSpec load(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / "physface_scene_defaults";
  fs::create_directories(dir);
  const std::string path = (dir / name).string();
  std::ofstream(path) << text;
  SceneSpec s;
  const Status st = load_scene(path, {}, &s);
  EXPECT_TRUE(st.ok) << st.message;
  return s;
}

void expect_same_layer(const LayerParams& a, const LayerParams& b, const char* name) {
  SCOPED_TRACE(name);
  EXPECT_EQ(a.alpha, b.alpha);
  EXPECT_EQ(a.beta, b.beta);
  EXPECT_EQ(a.strain_knee, b.strain_knee);
  EXPECT_EQ(a.volume, b.volume);
}

TEST(SceneDefaults, TheDocumentedTableIsWhatAnEmptySceneGets) {
  const std::string assets = PHYSFACE_ASSET_DIR;
  const SceneSpec doc = load("documented.toml", documented_scene());
  const SceneSpec empty = load("empty.toml", "[scene]\nname = \"face\"\nmesh = \"" + assets +
                                                 "/faces/mediapipe_canonical_face_model_open.obj\"\nmuscles = \"" + assets +
                                                 "/muscles/default.toml\"\nfacs = \"" + assets + "/facs/action_units.toml\"\n");
  EXPECT_EQ(doc.kind, empty.kind);
  EXPECT_EQ(doc.refine, empty.refine);
  EXPECT_EQ(doc.mesh_path, empty.mesh_path);
  EXPECT_EQ(doc.patch_nx, empty.patch_nx);
  EXPECT_EQ(doc.patch_ny, empty.patch_ny);
  EXPECT_EQ(doc.patch_spacing, empty.patch_spacing);
  EXPECT_EQ(doc.box.nx, empty.box.nx);
  EXPECT_EQ(doc.box.ny, empty.box.ny);
  EXPECT_EQ(doc.box.nz, empty.box.nz);
  EXPECT_EQ(doc.box.spacing, empty.box.spacing);
  EXPECT_EQ(doc.box.cross_struts, empty.box.cross_struts);
  EXPECT_EQ(doc.box.fixed, empty.box.fixed);
  const LatticeSpec &l = doc.lattice, &e = empty.lattice;
  EXPECT_EQ(l.dermis_depth, e.dermis_depth);
  EXPECT_EQ(l.fascia_depth, e.fascia_depth);
  EXPECT_EQ(l.bone_depth, e.bone_depth);
  EXPECT_EQ(l.normal_smoothing, e.normal_smoothing);
  EXPECT_EQ(l.node_mass, e.node_mass);
  EXPECT_EQ(l.damping, e.damping);
  EXPECT_EQ(l.spring_law, e.spring_law);
  EXPECT_EQ(l.gravity, e.gravity);
  expect_same_layer(l.epidermis, e.epidermis, "epidermis");
  expect_same_layer(l.dermis, e.dermis, "dermis");
  expect_same_layer(l.subcutaneous, e.subcutaneous, "subcutaneous");
  expect_same_layer(l.muscle, e.muscle, "muscle");
  EXPECT_EQ(doc.sim.integrator, empty.sim.integrator);
  EXPECT_EQ(doc.sim.dt, empty.sim.dt);
  EXPECT_EQ(doc.sim.linear_solver, empty.sim.linear_solver);
  EXPECT_EQ(doc.sim.cg_tolerance, empty.sim.cg_tolerance);
  EXPECT_EQ(doc.sim.cg_max_iterations, empty.sim.cg_max_iterations);
  EXPECT_EQ(doc.sim.threads, empty.sim.threads);
  EXPECT_EQ(doc.sim.max_steps, empty.sim.max_steps);
  const EquilibriumOptions &q = doc.equilibrium, &r = empty.equilibrium;
  EXPECT_EQ(q.solver, r.solver);
  EXPECT_EQ(q.load_steps, r.load_steps);
  EXPECT_EQ(q.static_tol_force, r.static_tol_force);
  EXPECT_EQ(q.tol_speed, r.tol_speed);
  EXPECT_EQ(q.tol_force, r.tol_force);
  EXPECT_EQ(q.max_time, r.max_time);
  EXPECT_EQ(q.check_every, r.check_every);
  EXPECT_EQ(q.ramp_time, r.ramp_time);
  EXPECT_EQ(doc.watchdog.max_strain, empty.watchdog.max_strain);
  EXPECT_EQ(doc.watchdog.max_speed_factor, empty.watchdog.max_speed_factor);
}

TEST(SceneDefaults, TheDefaultFaceSceneSetsNothingButItsFiles) {
  // assets/scenes/face.toml relies on the defaults: the built-in face is the documented table
  SceneSpec face;
  ASSERT_TRUE(load_scene("face", {}, &face).ok);
  const SceneSpec doc = load("documented.toml", documented_scene());
  EXPECT_EQ(face.lattice.dermis_depth, doc.lattice.dermis_depth);
  EXPECT_EQ(face.lattice.normal_smoothing, doc.lattice.normal_smoothing);
  expect_same_layer(face.lattice.dermis, doc.lattice.dermis, "dermis");
  expect_same_layer(face.lattice.muscle, doc.lattice.muscle, "muscle");
  EXPECT_EQ(face.equilibrium.tol_speed, doc.equilibrium.tol_speed);
  EXPECT_EQ(face.watchdog.max_strain, doc.watchdog.max_strain);
  EXPECT_EQ(fs::path(face.muscles_path).filename(), "default.toml");
}

}  // namespace
}  // namespace physface
