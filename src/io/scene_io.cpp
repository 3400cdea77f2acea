#include "physface/io/scene_io.h"

#include <filesystem>

#include "io/toml_reader_internal.h"
#include "physface/io/mesh_io.h"

namespace physface {

namespace fs = std::filesystem;

std::vector<std::string> builtin_scene_names() { return {"face", "patch", "lattice"}; }

namespace {

void read_layer(TomlTable t, LayerParams* p) {
  p->alpha = t.real("alpha", p->alpha, 0.0, {}, true);
  p->beta = t.real("beta", p->beta, 0.0, {}, true);
  p->strain_knee = t.real("strain_knee", p->strain_knee, 0.0);
  p->volume = t.real("volume", p->volume, 0.0);
  if (p->beta < p->alpha) t.fail_table("beta (" + std::to_string(p->beta) + ") must be >= alpha (" +
                                       std::to_string(p->alpha) + ")");
  t.done();
}

std::string resolve(const std::string& scene_file, const std::string& rel) {
  if (rel.empty()) return rel;
  if (rel.rfind("@assets/", 0) == 0) return (fs::path(asset_dir()) / rel.substr(8)).string();
  const fs::path p(rel);
  if (p.is_absolute()) return rel;
  return (fs::path(scene_file).parent_path() / p).lexically_normal().string();
}

// "a.b.c=value" into the table, creating sub-tables; the value is parsed as TOML
Status apply_override(toml::table& root, const std::string& text) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    return Status::error("--set " + text + ": expected section.key=value");
  const std::string key = text.substr(0, eq), value = text.substr(eq + 1);
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + value);
  } catch (const toml::parse_error& e) {
    // bare words are strings
    try { parsed = toml::parse("v = \"" + value + "\""); }
    catch (const toml::parse_error&) { return Status::error("--set " + text + ": the value is not valid TOML"); }
  }
  toml::table* t = &root;
  std::size_t start = 0;
  for (;;) {
    const auto dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty()) return Status::error("--set " + text + ": empty key component");
    if (dot == std::string::npos) {
      t->insert_or_assign(part, *parsed.get("v"));
      return Status::success();
    }
    toml::node* n = t->get(part);
    if (!n) {
      t->insert(part, toml::table{});
      n = t->get(part);
    }
    if (!n->is_table()) return Status::error("--set " + text + ": '" + part + "' is not a table");
    t = n->as_table();
    start = dot + 1;
  }
}

}  // namespace

Status load_scene(const std::string& name_or_path, const std::vector<std::string>& overrides, SceneSpec* out) {
  std::string path = name_or_path;
  for (const auto& b : builtin_scene_names())
    if (name_or_path == b) path = (fs::path(asset_dir()) / "scenes" / (b + ".toml")).string();
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    std::string names;
    for (const auto& b : builtin_scene_names()) names += (names.empty() ? "" : ", ") + b;
    return Status::error(name_or_path + ": no such scene file (built-in scenes: " + names + ")");
  }
  toml::table root;
  if (Status s = parse_toml_file(path, &root); !s) return s;
  for (const auto& o : overrides)
    if (Status s = apply_override(root, o); !s) return s;

  SceneSpec scene;
  scene.source = path;
  try {
    TomlTable top(path, root, "");
    {
      TomlTable t = top.sub("scene");
      scene.name = t.string("name", fs::path(path).stem().string());
      const std::string kind = t.string("kind", "face", {"face", "patch", "lattice"});
      scene.kind = kind == "face" ? SceneKind::face : kind == "patch" ? SceneKind::patch : SceneKind::lattice;
      scene.mesh_path = resolve(path, t.string("mesh", ""));
      scene.refine = t.integer("refine", 0, 0, 4);
      scene.muscles_path = resolve(path, t.string("muscles", ""));
      scene.facs_path = resolve(path, t.string("facs", ""));
      if (scene.kind == SceneKind::face && scene.mesh_path.empty()) t.fail_table("a face scene needs 'mesh'");
      t.done();
    }
    {
      TomlTable t = top.sub("patch");
      scene.patch_nx = t.integer("nx", scene.patch_nx, 2, 2000);
      scene.patch_ny = t.integer("ny", scene.patch_ny, 2, 2000);
      scene.patch_spacing = t.real("spacing", scene.patch_spacing, 0.0, {}, true);
      t.done();
    }
    {
      TomlTable t = top.sub("box");
      BoxLatticeSpec& b = scene.box;
      b.nx = t.integer("nx", b.nx, 2, 1000);
      b.ny = t.integer("ny", b.ny, 2, 1000);
      b.nz = t.integer("nz", b.nz, 2, 1000);
      b.spacing = t.real("spacing", b.spacing, 0.0, {}, true);
      b.cross_struts = t.boolean("cross_struts", b.cross_struts);
      b.fixed = t.string("fixed", b.fixed, {"corners", "bottom", "none"});
      t.done();
    }
    {
      TomlTable t = top.sub("lattice");
      LatticeSpec& l = scene.lattice;
      l.dermis_depth = t.real("dermis_depth", l.dermis_depth, 0.0, {}, true);
      l.fascia_depth = t.real("fascia_depth", l.fascia_depth, 0.0, {}, true);
      l.bone_depth = t.real("bone_depth", l.bone_depth, 0.0, {}, true);
      l.normal_smoothing = t.integer("normal_smoothing", l.normal_smoothing, 0, 1000);
      l.node_mass = t.real("node_mass", l.node_mass, 0.0, {}, true);
      l.damping = t.real("damping", l.damping, 0.0);
      const std::string law = t.string("spring_law", "continuous", {"continuous", "paper"});
      l.spring_law = law == "paper" ? SpringLaw::paper : SpringLaw::continuous;
      l.gravity = t.vec3("gravity", l.gravity);
      read_layer(t.sub("epidermis"), &l.epidermis);
      read_layer(t.sub("dermis"), &l.dermis);
      read_layer(t.sub("subcutaneous"), &l.subcutaneous);
      read_layer(t.sub("muscle"), &l.muscle);
      read_layer(t.sub("springs"), &scene.box.springs);
      if (!(l.bone_depth > l.fascia_depth)) t.fail_table("bone_depth must be greater than fascia_depth");
      // the box lattice shares mass, damping, law and gravity
      scene.box.node_mass = l.node_mass;
      scene.box.damping = l.damping;
      scene.box.spring_law = l.spring_law;
      scene.box.gravity = l.gravity;
      t.done();
    }
    {
      TomlTable t = top.sub("sim");
      const std::string name = t.string("integrator", "rk2-midpoint");
      if (!parse_integrator(name, &scene.sim.integrator)) {
        std::string names;
        for (const auto& n : integrator_names()) names += (names.empty() ? "" : ", ") + n;
        t.fail(*t.node("integrator"), "integrator", "'" + name + "' is not one of: " + names);
      }
      scene.sim.dt = t.real("dt", scene.sim.dt, 0.0, 10.0, true);
      scene.sim.linear_solver = t.string("linear_solver", "cg", {"cg", "ldlt"}) == "ldlt" ? LinearSolver::ldlt : LinearSolver::cg;
      scene.sim.cg_tolerance = t.real("cg_tolerance", scene.sim.cg_tolerance, 0.0, 1.0, true);
      scene.sim.cg_max_iterations = t.integer("cg_max_iterations", scene.sim.cg_max_iterations, 1, 100000);
      scene.sim.threads = static_cast<int>(t.integer("threads", scene.sim.threads, 1, SimOptions::kMaxThreads));
      scene.sim.max_steps = t.integer("max_steps", scene.sim.max_steps, 1, 1e12);
      t.done();
    }
    {
      TomlTable t = top.sub("equilibrium");
      EquilibriumOptions& e = scene.equilibrium;
      e.tol_speed = t.real("tol_speed", e.tol_speed, 0.0, {}, true);
      e.tol_force = t.real("tol_force", e.tol_force, 0.0, {}, true);
      e.max_time = t.real("max_time", e.max_time, 0.0, 1e7, true);
      e.check_every = t.integer("check_every", e.check_every, 1, 100000);
      e.ramp_time = t.real("ramp_time", e.ramp_time, 0.0, 1e4);
      const std::string solver = t.string("solver", "static", {"static", "newton", "dynamic"});
      e.solver = solver == "newton"  ? EquilibriumSolver::newton
               : solver == "dynamic" ? EquilibriumSolver::dynamic
                                     : EquilibriumSolver::lbfgs;
      e.load_steps = static_cast<int>(t.integer("load_steps", e.load_steps, 1, 1000));
      e.static_tol_force = t.real("static_tol_force", e.static_tol_force, 0.0, {}, true);
      t.done();
    }
    {
      TomlTable t = top.sub("watchdog");
      scene.watchdog.max_strain = t.real("max_strain", scene.watchdog.max_strain, 0.0, {}, true);
      scene.watchdog.max_speed_factor = t.real("max_speed_factor", scene.watchdog.max_speed_factor, 0.0, {}, true);
      t.done();
    }
    top.done();
  } catch (const TomlError& e) {
    return Status::error(e.message);
  }
  *out = std::move(scene);
  return Status::success();
}

}  // namespace physface
