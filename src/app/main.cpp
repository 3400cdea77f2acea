// physface: physically based facial modelling, analysis and animation (Terzopoulos & Waters 1990).
#include <CLI/CLI.hpp>
#include <iostream>

#include "app/commands.h"

int main(int argc, char** argv) {
  using namespace physface;
  CLI::App app{"physface: physically based facial animation (Terzopoulos & Waters 1990)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "physface 0.1.0");
  std::vector<std::pair<CLI::App*, Runner>> commands;
  auto reg = [&](Runner (*add)(CLI::App&)) {
    auto all = [](CLI::App*) { return true; };
    const std::size_t before = app.get_subcommands(all).size();
    Runner r = add(app);
    commands.emplace_back(app.get_subcommands(all)[before], std::move(r));
  };
  reg(add_info);
  reg(add_equilibrium);
  reg(add_compare);
  reg(add_muscles);
  reg(add_animate);
  reg(add_render);
  reg(add_batch);
  reg(add_bench);
  reg(add_demo);
  reg(add_panel);
  reg(add_synth_video);
  reg(add_analyze);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "physface: " << e.what() << "\n";
    return 2;
  }
  try {
    for (auto& [sub, run] : commands)
      if (sub->parsed()) {
        const int code = run();
        // a report the user asked for that never arrived (a full disk, a closed pipe) is a failure
        std::cout.flush();
        if (!std::cout) {
          std::cerr << "physface: could not write to standard output\n";
          return 2;
        }
        return code;
      }
  } catch (const UsageError& e) {
    std::cerr << "physface: " << e.message << "\n";
    return 2;
  }
  return 2;
}
