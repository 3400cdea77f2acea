// physface: physically based facial modelling, analysis and animation (Terzopoulos & Waters 1990).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <iostream>
#include <string>
#include <vector>

#include "app/commands.h"
#include "physface/core/suggest.h"

namespace {

// "did you mean" for a mistyped command or option: the first word that is not a command, or the
// first option the command does not have, against the names it could have been
std::string suggestion(CLI::App& app, int argc, char** argv) {
  auto all = [](CLI::App*) { return true; };
  std::vector<std::string> commands;
  for (CLI::App* s : app.get_subcommands(all)) commands.push_back(s->get_name());
  if (argc < 2) return "";
  const std::string first = argv[1];
  if (first.empty() || first[0] == '-') return "";
  CLI::App* sub = nullptr;
  for (CLI::App* s : app.get_subcommands(all))
    if (s->get_name() == first) sub = s;
  if (!sub) {
    // the caller prints this instead of CLI11's "A subcommand is required"
    const std::string hint = physface::did_you_mean(first, commands);
    return hint.empty() ? "; commands: " + [&] {
      std::string list;
      for (const std::string& c : commands) list += (list.empty() ? "" : ", ") + c;
      return list;
    }() : hint;
  }
  std::vector<std::string> options;
  for (const CLI::Option* o : sub->get_options())
    for (const std::string& n : o->get_lnames()) options.push_back("--" + n);
  for (int k = 2; k < argc; ++k) {
    std::string word = argv[k];
    if (word.rfind("--", 0) != 0) continue;
    word = word.substr(0, word.find('='));
    if (std::find(options.begin(), options.end(), word) != options.end()) continue;
    return physface::did_you_mean(word, options, "");
  }
  return "";
}

}  // namespace

int main(int argc, char** argv) {
  using namespace physface;
  CLI::App app{"physface: physically based facial animation (Terzopoulos & Waters 1990)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "physface " PHYSFACE_VERSION);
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
  reg(add_export_rig);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    const std::string hint = suggestion(app, argc, argv);
    const bool unknown_command = argc >= 2 && argv[1][0] != '-' &&
                                 [&] {
                                   for (CLI::App* s : app.get_subcommands([](CLI::App*) { return true; }))
                                     if (s->get_name() == argv[1]) return false;
                                   return true;
                                 }();
    if (unknown_command) std::cerr << "physface: '" << argv[1] << "' is not a command" << hint << "\n";
    else std::cerr << "physface: " << e.what() << hint << "\n";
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
