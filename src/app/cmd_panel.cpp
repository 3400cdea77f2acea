// panel: the interactive control panel (T&W90 §5.2). A desktop window by default; --tui gives the
// numbered terminal menu, --script FILE replays commands (in the window, or with --tui in the
// terminal). The state machine is app/panel.h; the window is app/panel_gui.cpp.
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "app/commands.h"
#include "app/face_view.h"
#include "app/panel.h"
#include "app/panel_gui.h"

namespace physface {

namespace {

constexpr std::size_t kMaxLine = 4096;

// the options that make `physface render` / `equilibrium` see the same scene and view
std::string scene_options(const SceneArgs& a, const ViewArgs& v) {
  std::ostringstream s;
  if (a.scene != "face") s << " --scene " << a.scene;
  if (!a.integrator.empty()) s << " --integrator " << a.integrator;
  if (a.dt != 0) s << " --dt " << std::setprecision(17) << a.dt;
  for (const auto& o : a.set) s << " --set " << o;
  const ViewArgs d;
  if (v.size != d.size) s << " --size " << v.size;
  if (v.supersample != d.supersample) s << " --supersample " << v.supersample;
  if (v.debug != d.debug) s << " --debug " << v.debug;
  const std::string out = s.str();
  return out.empty() ? out : out.substr(1);
}

std::vector<std::string> read_script(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError{"--script " + path + ": cannot open it"};
  std::vector<std::string> lines;
  std::string line;
  bool too_long = false;
  while (read_bounded_line(in, &line, kMaxLine, &too_long))
    lines.push_back(too_long ? "# (a line over 4096 characters was ignored)" : line);
  return lines;
}

int run_terminal(const World& world, ControlPanel& panel, const ViewArgs& view, std::istream& in, bool interactive,
                 bool strict) {
  // the still renderer starts on the first still (a session of meshes never opens GL)
  std::unique_ptr<FaceView> face;
  std::string face_error;
  Saver saver(world, [&](const SimState& s, const Controls& c, const std::string& v, Image* out) {
    if (!face && face_error.empty()) {
      try {
        face = std::make_unique<FaceView>(world, view);
      } catch (const UsageError& e) {
        face_error = e.message;
      }
    }
    if (!face) return Status::error(face_error);
    if (Status st = face->set_view(v); !st) return st;
    return face->draw(s, c, out);
  });
  TerminalMenu menu(panel, saver, interactive);
  if (interactive) std::cout << menu.banner() << "\n" << menu.menu() << "\n";
  std::string line;
  bool too_long = false;
  for (;;) {
    if (interactive) std::cout << menu.prompt() << std::flush;
    if (!read_bounded_line(in, &line, kMaxLine, &too_long)) {
      if (interactive) std::cout << "\n(end of input)\n";
      break;
    }
    if (too_long) {
      std::cout << "that line is longer than " << kMaxLine << " characters; ignored\n";
      if (interactive) std::cout << menu.menu() << "\n";
      continue;
    }
    const PanelReply r = menu.feed(line);
    if (!r.text.empty()) std::cout << r.text << "\n";
    std::cout << std::flush;
    if (r.quit) break;
  }
  return strict && menu.failures() > 0 ? 1 : 0;
}

}  // namespace

Runner add_panel(CLI::App& app) {
  auto* sub = app.add_subcommand("panel", "interactive control panel: dial muscles and the jaw live (window, --tui or --script)");
  auto args = std::make_shared<SceneArgs>();
  auto view = std::make_shared<ViewArgs>();
  auto tui = std::make_shared<bool>(false);
  auto strict = std::make_shared<bool>(false);
  auto script = std::make_shared<std::string>();
  auto folder = std::make_shared<std::string>(".");
  auto spf = std::make_shared<int>(5);
  auto dynamics = std::make_shared<std::string>("quasi-static");
  auto solver_iterations = std::make_shared<int>(40);
  auto live_ss = std::make_shared<int>(1);
  auto max_fps = std::make_shared<double>(60);
  auto quit_after = std::make_shared<double>(0);
  auto latency_log = std::make_shared<std::string>();
  args->add(sub);
  sub->add_option("--view", view->view, "initial camera: frontal | oblique | AZ,EL (degrees)")->capture_default_str();
  sub->add_option("--size", view->size, "image size WxH of the view and the stills")->capture_default_str();
  sub->add_option("--supersample", view->supersample, "anti-aliasing of saved stills (1..4), as in render")
      ->capture_default_str();
  sub->add_option("--debug", view->debug, "none | wireframe | layers | muscles | strain")->capture_default_str();
  sub->add_flag("--tui", *tui, "numbered menu in the terminal instead of the window");
  sub->add_option("--script", *script, "run the commands in FILE ('-' = standard input); with --tui in the terminal");
  sub->add_option("-o,--output", *folder, "folder for saved stills and meshes (created if missing)")->capture_default_str();
  sub->add_option("--dynamics", *dynamics,
                  "quasi-static: each frame continues a static solve under the dialed controls (the face shows the pose); "
                  "dynamic: the paper's RK2 relaxation, the controls ramped in")
      ->check(CLI::IsMember({"quasi-static", "dynamic"}))
      ->capture_default_str();
  sub->add_option("--solver-iterations", *solver_iterations, "quasi-static: L-BFGS iterations per displayed frame (1..100000)")
      ->capture_default_str();
  sub->add_option("--steps-per-frame", *spf, "simulation steps of the scene's sim.dt between displayed frames (1..1000; a refined face takes 4^refine steps for each)")->capture_default_str();
  sub->add_option("--live-supersample", *live_ss, "anti-aliasing of the live view (1..4)")->capture_default_str();
  sub->add_option("--max-fps", *max_fps, "cap on displayed frames per second (0 = none)")->capture_default_str();
  sub->add_option("--quit-after", *quit_after, "quit by itself after this many seconds (0 = never)")->capture_default_str();
  sub->add_option("--latency-log", *latency_log, "window: log each control change and when its frame was shown (steady clock)");
  sub->add_flag("--strict", *strict, "exit 1 if any command was rejected or a save failed");
  return [=] {
    if (*spf < 1 || *spf > 1000) throw UsageError{"--steps-per-frame " + std::to_string(*spf) + ": must lie in 1..1000"};
    if (*solver_iterations < 1 || *solver_iterations > 100000)
      throw UsageError{"--solver-iterations " + std::to_string(*solver_iterations) + ": must lie in 1..100000"};
    if (*live_ss < 1 || *live_ss > 4) throw UsageError{"--live-supersample " + std::to_string(*live_ss) + ": must lie in 1..4"};
    if (*max_fps < 0 || *max_fps > 1000) throw UsageError{"--max-fps: must lie in 0..1000"};
    if (*quit_after < 0) throw UsageError{"--quit-after: must be 0 or more seconds"};
    int w = 0, h = 0;
    parse_size(view->size, &w, &h);
    parse_debug_view(view->debug);
    if (view->supersample < 1 || view->supersample > 4)
      throw UsageError{"--supersample " + std::to_string(view->supersample) + ": must lie in 1..4"};
    const bool gui = !*tui;
    const char* display = std::getenv("DISPLAY");
    if (gui && (!display || !*display))
      throw UsageError{"panel: no display ($DISPLAY is not set). Use --tui for the terminal menu, or run under "
                       "xvfb-run -a physface panel ..."};
    std::vector<std::string> lines;
    const bool from_stdin = *script == "-";
    if (!script->empty() && !from_stdin) lines = read_script(*script);
    World world;
    load_world_or_throw(*args, &world);
    print_warnings(world);
    PanelOptions po;
    // steps of the scene's sim.dt: a refined face (sim.dt / 4^refine) takes 4^refine as many per
    // frame, so the live view advances the same simulated time per frame at any refinement
    po.steps_per_frame = *spf * world.scene.sim.substeps;
    po.quasi_static = *dynamics == "quasi-static";
    po.static_iterations_per_frame = *solver_iterations;
    po.view = view->view;
    po.defer_frames = gui;
    po.render_args = scene_options(*args, *view);
    {
      Status s;
      camera_preset(view->view, Vec3::Zero(), 1.0, &s);
      if (!s) throw UsageError{"--view: " + s.message};
    }
    ControlPanel panel(world, po);
    if (PanelReply r = panel.execute("folder " + *folder); !r.ok) throw UsageError{"--output: " + r.text};
    if (!gui) {
      // --tui alone: the menu with prompts; --tui --script: the commands echoed, no prompts
      if (script->empty() || from_stdin) return run_terminal(world, panel, *view, std::cin, script->empty(), *strict);
      std::ifstream in(*script, std::ios::binary);
      return run_terminal(world, panel, *view, in, false, *strict);
    }
    GuiOptions go;
    go.stills = *view;
    go.live_supersample = *live_ss;
    go.max_fps = *max_fps;
    go.script = std::move(lines);
    go.script_from_stdin = from_stdin;
    go.quit_after = *quit_after;
    go.strict = *strict;
    go.latency_log = *latency_log;
    try {
      return run_panel_gui(world, panel, go);
    } catch (const std::exception& e) {  // cv::Exception from HighGUI
      throw UsageError{std::string("panel: the window failed: ") + e.what()};
    }
  };
}

}  // namespace physface
