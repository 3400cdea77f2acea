// info, equilibrium, compare, muscles: the solver from the command line, no GL anywhere.
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "app/commands.h"
#include "app/output_files.h"
#include "physface/io/mesh_io.h"
#include "physface/sim/forces.h"

namespace physface {

namespace fs = std::filesystem;

void SceneArgs::add(CLI::App* app) {
  app->add_option("--scene", scene, "built-in scene (face, patch, lattice) or a scene .toml file")->capture_default_str();
  app->add_option("--integrator", integrator,
                  "euler | explicit-euler | symplectic-euler | rk2-midpoint | rk2-heun | rk4 | implicit-euler "
                  "(default: the scene's sim.integrator, rk2-midpoint for face, patch and lattice)");
  app->add_option("--solver", solver,
                  "static | newton | dynamic: how a still reaches its equilibrium (L-BFGS, Newton-Raphson, or the paper's "
                  "relaxation; default: the scene's equilibrium.solver, static)")
      ->check(CLI::IsMember({"static", "newton", "dynamic"}));
  app->add_option("--dt", dt, "time step in s, > 0 (default: the scene's sim.dt, 0.02 for the face)")->each([this](const std::string&) { dt_given = true; });
  app->add_option("--set", set, "override a scene value: section.key=value (repeatable)");
  app->add_flag("--verbose", verbose, "print the repairs made to the mesh and lattice");
}

std::vector<std::string> SceneArgs::overrides() const {
  std::vector<std::string> o = set;
  if (!integrator.empty()) o.push_back("sim.integrator=\"" + integrator + "\"");
  if (!solver.empty()) o.push_back("equilibrium.solver=\"" + solver + "\"");
  if (dt_given) {  // --dt 0 is passed on, to be refused by the scene's range check like a file's dt = 0
    std::ostringstream s;
    s << std::setprecision(17) << "sim.dt=" << dt;
    if (s.str().find_first_of(".eE", 7) == std::string::npos) s << ".0";
    o.push_back(s.str());
  }
  return o;
}

void ControlArgs::add(CLI::App* app) {
  app->add_option("--expression", expressions,
                  "NAME[:EMPHASIS], emphasis 0..2 or 0%..200%, default 1 (repeatable; anger, disgust, fear, happiness, "
                  "sadness, surprise)");
  app->add_option("--au", aus, "N[:INTENSITY] FACS action unit, intensity 0..2 or 0%..200%, default 1 (repeatable; "
                               "`physface muscles` lists them)");
  app->add_option("--muscle", muscles, "NAME=C, contraction 0..1 or 0%..100% (repeatable)");
  app->add_option("--jaw", jaw, "jaw rotation in degrees, within the muscle set's [jaw] range (0..25 on the default face)")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            double v = 0;
            const char* end = text.data() + text.size();
            const auto r = std::from_chars(text.data(), end, v);
            if (text.empty() || r.ec != std::errc() || r.ptr != end || !std::isfinite(v))
              return "'" + text + "' is not a finite number of degrees";
            return "";
          },
          "DEGREES"))
      ->each([this](const std::string&) { jaw_given = true; });
}

ControlRequest ControlArgs::request() const {
  ControlRequest r;
  for (const auto& e : expressions) {
    ControlRequest::Expr x;
    if (Status s = parse_expression_arg(e, &x); !s) throw UsageError{s.message};
    r.expressions.push_back(x);
  }
  for (const auto& a : aus) {
    ControlRequest::Au x;
    if (Status s = parse_au_arg(a, &x); !s) throw UsageError{s.message};
    r.aus.push_back(x);
  }
  for (const auto& m : muscles) {
    ControlRequest::Muscle x;
    if (Status s = parse_muscle_arg(m, &x); !s) throw UsageError{s.message};
    r.muscles.push_back(x);
  }
  if (jaw_given) r.jaw_deg = jaw;
  return r;
}

void load_world_or_throw(const SceneArgs& args, World* world) {
  if (Status s = load_world(args.scene, args.overrides(), world); !s) throw UsageError{s.message};
  world->verbose = args.verbose;
}

void print_warnings(const World& world) {
  // only `info` and --verbose show them: expected repairs of the default face are not news
  if (!world.verbose) return;
  for (const auto& w : world.warnings) std::cerr << "physface: warning: " << w << "\n";
}

Runner add_info(CLI::App& app) {
  auto* sub = app.add_subcommand("info", "print the lattice of a scene: nodes, springs and elements per layer");
  auto args = std::make_shared<SceneArgs>();
  auto json = std::make_shared<bool>(false);
  args->add(sub);
  sub->add_flag("--json", *json, "machine-readable output");
  return [args, json] {
    World w;
    load_world_or_throw(*args, &w);
    w.verbose = true;
    print_warnings(w);
    const FaceModel& m = w.model;
    int nodes[kNumNodeLayers] = {}, fixed[kNumNodeLayers] = {}, springs[kNumSpringLayers] = {};
    int tets[kNumSpringLayers] = {}, prisms[kNumSpringLayers] = {};
    for (Index n = 0; n < m.n_nodes; ++n) {
      ++nodes[static_cast<int>(m.node_layer[n])];
      if (m.node_inv_mass[n] == 0) ++fixed[static_cast<int>(m.node_layer[n])];
    }
    for (Index k = 0; k < m.n_springs; ++k) ++springs[static_cast<int>(m.spring_layer[k])];
    for (const auto& e : m.volumes) ++(e.n_nodes == 4 ? tets : prisms)[e.layer];
    nlohmann::json j;
    j["scene"] = w.scene.name;
    j["source"] = w.scene.source;
    j["surface"] = {{"vertices", m.surface.n_vertices()}, {"triangles", m.surface.n_triangles()}};
    j["nodes"] = m.n_nodes;
    j["mobile_nodes"] = m.mobile_nodes.size();
    j["springs"] = m.n_springs;
    j["volume_elements"] = m.volumes.size();
    j["muscles"] = w.rig.n_muscles();
    j["drive_nodes"] = m.drives.size();
    j["integrator"] = integrator_name(w.scene.sim.integrator);
    j["dt"] = w.scene.sim.dt;
    for (int l = 0; l < kNumNodeLayers; ++l)
      if (nodes[l]) j["node_layers"][node_layer_name(static_cast<NodeLayer>(l))] = {{"nodes", nodes[l]}, {"fixed", fixed[l]}};
    for (int l = 0; l < kNumSpringLayers; ++l)
      if (springs[l] || tets[l] || prisms[l])
        j["spring_layers"][spring_layer_name(static_cast<SpringLayer>(l))] = {
            {"springs", springs[l]}, {"tetrahedra", tets[l]}, {"prisms", prisms[l]}};
    if (*json) {
      std::cout << j.dump(2) << "\n";
      return 0;
    }
    std::cout << "scene " << w.scene.name << " (" << w.scene.source << ")\n"
              << "surface: " << m.surface.n_vertices() << " vertices, " << m.surface.n_triangles() << " triangles\n"
              << "lattice: " << m.n_nodes << " nodes (" << m.mobile_nodes.size() << " mobile), " << m.n_springs
              << " springs, " << m.volumes.size() << " volume elements\n";
    std::cout << "  node layer      nodes  fixed\n";
    for (int l = 0; l < kNumNodeLayers; ++l)
      if (nodes[l])
        std::cout << "  " << std::left << std::setw(14) << node_layer_name(static_cast<NodeLayer>(l)) << std::right
                  << std::setw(6) << nodes[l] << std::setw(7) << fixed[l] << "\n";
    std::cout << "  spring layer  springs  tetrahedra  prisms\n";
    for (int l = 0; l < kNumSpringLayers; ++l)
      if (springs[l] || tets[l] || prisms[l])
        std::cout << "  " << std::left << std::setw(13) << spring_layer_name(static_cast<SpringLayer>(l)) << std::right
                  << std::setw(8) << springs[l] << std::setw(12) << tets[l] << std::setw(8) << prisms[l] << "\n";
    std::cout << "muscles: " << w.rig.n_muscles() << " (" << m.drives.size() << " driven fascia nodes)"
              << (m.has_jaw ? ", jaw: " + std::to_string(m.jaw_nodes.size()) + " bone nodes on the mandible" : std::string())
              << "\nintegrator " << integrator_name(w.scene.sim.integrator) << ", dt " << w.scene.sim.dt;
    if (w.scene.refine > 0) {
      const int k = w.scene.sim.substeps;
      std::cout << " (sim.dt " << w.scene.sim.dt * k << " / " << k << ": refined " << w.scene.refine
                << "x, its epidermis springs and volume weights " << k << "x the scene's; docs/model.md)";
    }
    std::cout << "\n";
    return 0;
  };
}

Runner add_equilibrium(CLI::App& app) {
  auto* sub = app.add_subcommand("equilibrium", "settle a scene under the given controls and write the epidermis mesh");
  auto args = std::make_shared<SceneArgs>();
  auto controls = std::make_shared<ControlArgs>();
  auto out = std::make_shared<std::string>();
  auto json = std::make_shared<std::string>();
  args->add(sub);
  controls->add(sub);
  sub->add_option("-o,--output", *out, "output mesh (.obj, .ply, .stl)")->required();
  sub->add_option("--summary-json", *json, "also write the run summary as JSON here");
  return [args, controls, out, json] {
    check_output_path(*out);
    if (!json->empty()) {
      check_output_directory(*json);
      check_distinct_outputs(*out, *json, "--summary-json");
    }
    const ControlRequest request = controls->request();
    World w;
    load_world_or_throw(*args, &w);
    print_warnings(w);
    SettleResult r;
    if (Status s = settle(w, request, &r, progress_every(10.0, std::cerr, w), static_progress_every(10.0, std::cerr, w)); !s)
      throw UsageError{s.message};
    // a failure is one line: the static solve's fallback, if any, goes into it
    const std::string after = r.note.empty() ? "" : " (" + r.note + ")";
    const auto& sum = r.summary;
    if (!sum.usable()) {
      std::cerr << "physface: " << sum.message << after << "\n";
      return 3;
    }
    if (Index bad = first_inverted_element(w.model, r.state); bad >= 0) {
      std::cerr << "physface: scene '" << w.scene.name << "': " << describe_element(w.model, bad)
                << " is inverted at equilibrium; not writing it. Lower the contractions or raise the volume stiffness" << after << "\n";
      return 3;
    }
    if (!r.note.empty()) std::cerr << "physface: " << r.note << "\n";
    if (Status s = write_mesh(*out, surface_positions(w.model, r.state), w.model.surface.triangles); !s)
      throw UsageError{s.message};
    if (!json->empty()) {
      nlohmann::json j = {{"scene", w.scene.name}, {"solver", r.note.empty() ? equilibrium_solver_name(r.solver) : "dynamic"},
                          {"integrator", integrator_name(w.scene.sim.integrator)},
                          {"dt", w.scene.sim.dt}, {"steps", sum.steps}, {"sim_time", sum.sim_time},
                          {"static_iterations", r.statics.iterations}, {"fell_back", !r.note.empty()},
                          {"wall_seconds", sum.wall_seconds}, {"max_force", sum.final_residual.max_force},
                          {"energy", potential_energy(w.model, r.state.x.data(), r.state.drive_target.data())},
                          {"max_speed", sum.final_residual.max_speed}, {"output", *out}};
      // the mesh without its summary would be a partial result: both or neither
      if (Status s = write_text_file(*json, j.dump(2) + "\n"); !s) {
        std::error_code ec;
        fs::remove(*out, ec);
        throw UsageError{s.message + " (" + *out + " removed)"};
      }
    }
    std::cout << "settled '" << w.scene.name << "' " << settle_account(w, r) << "\nwrote " << *out << "\n";
    if (!json->empty()) std::cout << "wrote " << *json << "\n";
    return 0;
  };
}

Runner add_compare(CLI::App& app) {
  auto* sub = app.add_subcommand("compare", "max and RMS vertex distance between two meshes with the same vertices");
  auto a = std::make_shared<std::string>(), b = std::make_shared<std::string>();
  auto tol = std::make_shared<double>(1e-6);
  sub->add_option("A", *a, "first mesh")->required();
  sub->add_option("B", *b, "second mesh")->required();
  sub->add_option("--tol", *tol, "largest allowed vertex distance (mesh units)")->capture_default_str();
  return [a, b, tol] {
    if (!std::isfinite(*tol) || *tol < 0) throw UsageError{"--tol " + std::to_string(*tol) + ": must be a finite distance >= 0"};
    TriMesh ma, mb;
    std::vector<std::string> warnings;
    if (Status s = read_mesh(*a, &ma, warnings); !s) throw UsageError{s.message};
    if (Status s = read_mesh(*b, &mb, warnings); !s) throw UsageError{s.message};
    if (ma.n_vertices() != mb.n_vertices())
      throw UsageError{*a + " has " + std::to_string(ma.n_vertices()) + " vertices but " + *b + " has " +
                       std::to_string(mb.n_vertices())};
    Real max_d = 0, sum2 = 0;
    Index worst = 0;
    for (Index v = 0; v < ma.n_vertices(); ++v) {
      const Real d = (ma.vertices.col(v) - mb.vertices.col(v)).norm();
      sum2 += d * d;
      if (d > max_d) { max_d = d; worst = v; }
    }
    const Real rms = std::sqrt(sum2 / ma.n_vertices());
    std::cout << "max " << max_d << " (vertex " << worst << "), rms " << rms << ", tolerance " << *tol << ": "
              << (max_d <= *tol ? "within" : "BEYOND") << "\n";
    return max_d <= *tol ? 0 : 1;
  };
}

Runner add_muscles(CLI::App& app) {
  auto* sub = app.add_subcommand("muscles", "list the scene's muscles, action units and expressions");
  auto args = std::make_shared<SceneArgs>();
  args->add(sub);
  return [args] {
    World w;
    load_world_or_throw(*args, &w);
    const MuscleRig& rig = w.rig;
    std::cout << "muscles (" << rig.n_muscles() << "):\n";
    for (Index i = 0; i < rig.n_muscles(); ++i)
      std::cout << "  " << std::left << std::setw(42) << rig.names[i] << std::setw(10) << muscle_type_name(rig.types[i])
                << rig.num[i] << " fascia nodes\n";
    if (rig.jaw.enabled)
      std::cout << "jaw: " << rig.jaw.min_deg << " to " << rig.jaw.max_deg << " degrees, " << w.model.jaw_nodes.size()
                << " bone nodes\n";
    if (w.model.has_eyes) {
      std::cout << "eyes: 2 eyeballs of radius " << w.model.eyes.eye[0].radius;
      if (w.model.has_eye_contact())
        std::cout << ", lid contact " << w.model.contact_stiffness << " on " << w.model.contact_nodes.size()
                  << " skin nodes and " << w.model.lid_pairs.size() << " margin pairs";
      else std::cout << ", no lid contact";
      std::cout << "\n";
    }
    std::cout << "action units (" << w.facs.aus.size() << "):\n";
    for (const auto& au : w.facs.aus) {
      std::cout << std::right << "  AU " << std::setw(3) << au.id << std::left << "  " << std::setw(26) << au.name;
      for (const auto& m : au.muscles) std::cout << " " << rig.names[m.muscle] << "*" << m.weight;
      if (au.jaw_deg != 0) std::cout << " jaw " << au.jaw_deg << " deg";
      std::cout << "\n";
    }
    if (!w.facs.unexpressed.empty()) {
      std::cout << "not expressed:\n";
      for (const auto& [id, why] : w.facs.unexpressed)
        std::cout << std::right << "  AU " << std::setw(3) << id << "  " << why << "\n";
    }
    std::cout << "expressions (" << w.facs.expressions.size() << "):\n";
    for (const auto& e : w.facs.expressions) {
      std::cout << "  " << std::setw(10) << e.name << " FACS " << std::setw(14) << e.prototype << " uses";
      for (const auto& a : e.aus) std::cout << " AU" << a.au << "*" << a.intensity;
      for (const auto& m : e.muscles) std::cout << " " << rig.names[m.muscle] << "*" << m.weight;
      if (e.jaw_deg != 0) std::cout << " jaw " << e.jaw_deg << " deg";
      std::cout << "\n";
    }
    return 0;
  };
}

}  // namespace physface
