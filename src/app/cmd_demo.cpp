// physface demo: the main job on the embedded default face.
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>

#include "app/commands.h"
#include "physface/io/mesh_io.h"

namespace physface {

namespace fs = std::filesystem;

Runner add_demo(CLI::App& app) {
  auto* sub = app.add_subcommand("demo", "settle the default face relaxed, with the jaw open and in the six expressions");
  auto out = std::make_shared<std::string>("out");
  auto args = std::make_shared<SceneArgs>();
  args->add(sub);
  sub->add_option("-o,--output", *out, "output directory (created if missing)")->capture_default_str();
  return [out, args] {
    std::error_code ec;
    fs::create_directories(*out, ec);
    if (ec || !fs::is_directory(*out)) throw UsageError{*out + ": cannot create the output directory (" + ec.message() + ")"};
    const auto t0 = std::chrono::steady_clock::now();
    World w;
    load_world_or_throw(*args, &w);
    print_warnings(w);
    std::cout << "built '" << w.scene.name << "': " << w.model.n_nodes << " nodes, " << w.model.n_springs << " springs, "
              << w.model.volumes.size() << " volume elements, " << w.rig.n_muscles() << " muscles in " << std::fixed
              << std::setprecision(3) << w.build_seconds << " s\n";
    struct Shot { std::string name; ControlRequest request; };
    std::vector<Shot> shots;
    shots.push_back({"relaxed", {}});
    {
      ControlRequest r;
      r.jaw_deg = 12.0;
      shots.push_back({"jaw_rotated", r});
    }
    for (const auto& e : w.facs.expressions) {
      ControlRequest r;
      r.expressions.push_back({e.name, 1.0});
      shots.push_back({e.name, r});
    }
    int failures = 0;
    for (const auto& shot : shots) {
      SettleResult r;
      if (Status s = settle(w, shot.request, &r); !s) throw UsageError{s.message};
      if (!r.summary.usable()) {
        std::cerr << "physface: " << shot.name << ": " << r.summary.message << "\n";
        ++failures;
        continue;
      }
      const std::string path = (fs::path(*out) / (shot.name + ".obj")).string();
      if (Status s = write_mesh(path, surface_positions(w.model, r.state), w.model.surface.triangles); !s)
        throw UsageError{s.message};
      std::cout << "  " << std::left << std::setw(12) << shot.name << std::right << " settled in " << std::setw(6)
                << r.summary.steps << " steps (" << std::setprecision(3) << r.summary.wall_seconds << " s) -> " << path
                << "\n";
    }
    std::cout << "demo finished in " << std::setprecision(2)
              << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s\n";
    return failures ? 3 : 0;
  };
}

}  // namespace physface
