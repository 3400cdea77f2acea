#pragma once
// Sub-commands of the physface executable. Each registers its options on a CLI11 sub-app and
// returns the callback that runs it; main() maps errors to exit codes (2 = bad input).
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include "physface/app/session.h"

namespace physface {

using Runner = std::function<int()>;

/// Options shared by every simulating command.
struct SceneArgs {
  std::string scene = "face";
  std::string integrator;
  std::string solver;  // static | newton | dynamic: how stills settle (equilibrium.solver)
  double dt = 0;
  bool dt_given = false;
  std::vector<std::string> set;
  bool verbose = false;
  void add(CLI::App* app);
  /// scene overrides from --integrator, --solver, --dt and --set
  std::vector<std::string> overrides() const;
};

struct ControlArgs {
  std::vector<std::string> expressions, aus, muscles;
  double jaw = 0;
  bool jaw_given = false;
  void add(CLI::App* app);
  ControlRequest request() const;  // throws UsageError on malformed values
};

Runner add_info(CLI::App& app);
Runner add_equilibrium(CLI::App& app);
Runner add_compare(CLI::App& app);
Runner add_muscles(CLI::App& app);
Runner add_bench(CLI::App& app);
Runner add_animate(CLI::App& app);
Runner add_demo(CLI::App& app);
Runner add_render(CLI::App& app);
Runner add_batch(CLI::App& app);
Runner add_panel(CLI::App& app);
Runner add_synth_video(CLI::App& app);
Runner add_analyze(CLI::App& app);
Runner add_export_rig(CLI::App& app);

/// Loads a world or throws UsageError with the message.
void load_world_or_throw(const SceneArgs& args, World* world);

/// Prints warnings to stderr.
void print_warnings(const World& world);

}  // namespace physface
