// physface animate: runs an animation script through the simulation at the scene's dt and writes
// a frame every `frame_every` steps (video, PNG frames, and/or surface meshes).
#include <cctype>
#include <cmath>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <unistd.h>

#include "app/commands.h"
#include "app/face_view.h"
#include "physface/io/image_io.h"
#include "physface/io/mesh_io.h"
#include "physface/io/timeline_io.h"

namespace physface {

namespace fs = std::filesystem;

Runner add_animate(CLI::App& app) {
  auto* sub = app.add_subcommand("animate", "run an animation script and write its frames (video, PNGs or meshes)");
  auto args = std::make_shared<SceneArgs>();
  auto view = std::make_shared<ViewArgs>();
  auto script = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto meshes = std::make_shared<bool>(false);
  auto no_render = std::make_shared<bool>(false);
  auto fps = std::make_shared<double>(25.0);
  auto dynamics = std::make_shared<std::string>("dynamic");
  args->add(sub);
  sub->add_option("--script", *script, "animation script (.toml)")->required();
  sub->add_option("-o,--output", *out, "out.mp4 / out.avi (video), or a directory (PNG frames)")->required();
  sub->add_flag("--meshes", *meshes, "also write each frame's epidermis as OBJ (output must be a directory)");
  sub->add_flag("--no-render", *no_render, "write meshes only: no images, no GL context");
  sub->add_option("--fps", *fps, "video frame rate; quasi-static: also frames per second of the script's time")->capture_default_str();
  sub->add_option("--dynamics", *dynamics,
                  "dynamic: the paper's RK2 physics, a frame every frame_every steps (the tissue lags the script); "
                  "quasi-static: every frame the equilibrium under the script's controls at its time, fps frames per second")
      ->check(CLI::IsMember({"dynamic", "quasi-static"}))
      ->capture_default_str();
  sub->add_option("--view", view->view, "frontal | oblique | AZ,EL")->capture_default_str();
  sub->add_option("--size", view->size, "image size WxH")->capture_default_str();
  return [=] {
    const auto t0 = std::chrono::steady_clock::now();
    std::string ext = fs::path(*out).extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const bool to_video = ext == ".mp4" || ext == ".avi";
    std::error_code ec;
    // `-o clip.gif` must not become a directory of PNGs named clip.gif
    if (!to_video && !ext.empty() && !fs::is_directory(*out, ec))
      throw UsageError{*out + ": '" + ext + "' is not a video format animate writes (use .mp4 or .avi, or a directory "
                       "name without an extension for PNG frames)"};
    if (to_video) {
      if (*meshes || *no_render) throw UsageError{*out + ": --meshes and --no-render need a directory as output"};
      const fs::path dir = fs::path(*out).has_parent_path() ? fs::path(*out).parent_path() : fs::path(".");
      if (!fs::is_directory(dir, ec)) throw UsageError{*out + ": the directory " + dir.string() + " does not exist"};
    } else if (fs::exists(*out, ec) && !fs::is_directory(*out, ec)) {
      throw UsageError{*out + ": exists and is not a directory"};
    }
    if (!(*fps > 0 && *fps <= 240)) throw UsageError{"--fps must lie in (0, 240]"};
    Timeline timeline;
    if (Status s = load_timeline(*script, &timeline); !s) throw UsageError{s.message};
    World w;
    load_world_or_throw(*args, &w);
    print_warnings(w);
    // resolve every event once up front so a typo fails before any frame is written
    for (const auto& e : timeline.events) {
      Controls c;
      if (Status s = resolve_controls(w.rig, w.facs, e.request, &c); !s) throw UsageError{e.source + ": " + s.message};
    }
    if (!to_video) {  // created only once the script and the scene are known to be good
      fs::create_directories(*out, ec);
      if (ec || !fs::is_directory(*out)) throw UsageError{*out + ": cannot create the output directory"};
      if (access(out->c_str(), W_OK) != 0) throw UsageError{*out + ": the output directory is not writable"};
    }
    std::unique_ptr<FaceView> face;
    if (!*no_render) face = std::make_unique<FaceView>(w, *view);
    std::unique_ptr<VideoSink> video;
    if (to_video) {
      Status s;
      video = VideoSink::open(*out, *fps, face->options().width, face->options().height, &s);
      if (!video) throw UsageError{s.message};
    }
    const FaceModel& m = w.model;
    const SimOptions& opt = w.scene.sim;
    SimState state = make_rest_state(m);
    SimScratch scratch = make_scratch(m);
    Controls controls;
    const auto n_steps = static_cast<std::int64_t>(std::llround(timeline.duration / opt.dt));
    // frame_every counts steps of the scene's sim.dt: a refined face, stepping at a fraction of it,
    // takes that many more steps per frame, so a script gives the same frames at any refinement
    const std::int64_t frame_every = static_cast<std::int64_t>(timeline.frame_every) * opt.substeps;
    int frames = 0;
    double sim_seconds = 0, draw_seconds = 0;
    auto write_frame = [&]() {
      const auto td = std::chrono::steady_clock::now();
      char name[32];
      std::snprintf(name, sizeof name, "frame_%06d", frames);
      if (face) {
        Image image;
        if (Status s = face->draw(state, controls, &image); !s) throw UsageError{s.message};
        if (video) {
          if (Status s = video->write(image); !s) throw UsageError{s.message};
        } else if (Status s = write_png((fs::path(*out) / (std::string(name) + ".png")).string(), image); !s) {
          throw UsageError{s.message};
        }
      }
      if (*meshes || *no_render)
        if (Status s = write_mesh((fs::path(*out) / (std::string(name) + ".obj")).string(),
                                  surface_positions(m, state), m.surface.triangles); !s)
          throw UsageError{s.message};
      draw_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - td).count();
      ++frames;
    };
    if (*dynamics == "quasi-static") {
      // frame f shows the equilibrium under the script's controls at t = f / fps, solved warm from
      // frame f - 1: the apex pose is on screen at its apex time, and the clip lasts the script's time
      const auto n_frames = static_cast<std::int64_t>(std::floor(timeline.duration * *fps + 1e-9)) + 1;
      StaticOptions so;
      so.tol_force = w.scene.equilibrium.static_tol_force;
      so.max_iterations = 20000;
      std::int64_t iterations = 0;
      for (std::int64_t f = 0; f < n_frames; ++f) {
        state.t = static_cast<Real>(f) / *fps;
        if (Status s = resolve_controls(w.rig, w.facs, timeline.at(state.t), &controls); !s) throw UsageError{s.message};
        apply_controls(m, w.rig, controls, state);
        const auto ts = std::chrono::steady_clock::now();
        const StaticSummary sum = solve_static_lbfgs(m, so, state, scratch);
        sim_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
        iterations += sum.iterations;
        const WatchdogReport report = check_state(m, opt, w.scene.watchdog, state);
        if (!report.ok || sum.stop == StaticStop::singular) {
          std::cerr << "physface: " << (report.ok ? sum.message : watchdog_message(m, opt, state, report)) << " (frame "
                    << frames << ")\n";
          if (video) video->close();
          return 3;
        }
        write_frame();
      }
      if (video)
        if (Status s = video->close(); !s) throw UsageError{s.message};
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::cout << "animated " << timeline.duration << " s quasi-statically: " << frames << " frames at " << *fps
                << " frames/s, each an equilibrium (" << iterations << " L-BFGS iterations), wrote "
                << (video ? video->description() : *out) << std::fixed << std::setprecision(2) << "; wall " << wall
                << " s (solving " << sim_seconds << " s, frames " << draw_seconds << " s)\n";
      return 0;
    }
    for (std::int64_t k = 0; k <= n_steps; ++k) {
      // the controls follow the script at every step; the physics takes them from there
      if (Status s = resolve_controls(w.rig, w.facs, timeline.at(state.t), &controls); !s) throw UsageError{s.message};
      apply_controls(m, w.rig, controls, state);
      if (k % frame_every == 0) {
        const WatchdogReport report = check_state(m, opt, w.scene.watchdog, state);
        if (!report.ok) {
          std::cerr << "physface: " << watchdog_message(m, opt, state, report) << " (frame " << frames << ")\n";
          if (video) video->close();
          return 3;
        }
        write_frame();
      }
      if (k == n_steps) break;
      const auto ts = std::chrono::steady_clock::now();
      step(m, opt, state, scratch);
      sim_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
    }
    if (video)
      if (Status s = video->close(); !s) throw UsageError{s.message};
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "animated " << timeline.duration << " s of simulated time in " << n_steps << " steps ("
              << std::fixed << std::setprecision(0) << n_steps / std::max(sim_seconds, 1e-9) << " steps/s), wrote "
              << frames << " frames to " << (video ? video->description() : *out) << std::setprecision(2)
              << "; wall " << wall << " s (simulation " << sim_seconds << " s, frames " << draw_seconds << " s)\n";
    return 0;
  };
}

}  // namespace physface
