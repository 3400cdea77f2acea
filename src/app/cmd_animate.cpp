// physface animate: runs an animation script through the simulation at the scene's dt and writes
// a frame every `frame_every` steps (video, PNG frames, and/or surface meshes).
#include <cctype>
#include <cmath>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <unistd.h>

#include "app/commands.h"
#include "app/face_view.h"
#include "app/output_files.h"
#include "app/rig_bake.h"
#include "physface/io/image_io.h"
#include "physface/io/mesh_io.h"
#include "physface/io/timeline_io.h"

namespace physface {

namespace fs = std::filesystem;

namespace {

// animate -o clip.glb: the script's events baked as morph targets (one per distinct request, at
// full weight), the frames as weight tracks over them and a jaw rotation track, and how far that
// linear approximation falls from the simulated frames
class RigRecorder {
 public:
  // bakes the targets; false with *failure when a settle fails (exit 3)
  bool bake(const World& w, const Timeline& timeline, std::string* failure) {
    BakedShape relaxed;
    if (!bake_shape(w, ControlRequest{}, "relaxed", &relaxed, failure)) return false;
    relaxed_ = relaxed.positions;
    for (const auto& e : timeline.events) {
      const std::string name = request_shape_name(w, e.request);
      std::size_t k = 0;
      while (k < shapes_.size() && shapes_[k].name != name) ++k;
      if (k == shapes_.size()) {
        BakedShape s;
        if (!bake_shape(w, e.request, name, &s, failure)) return false;
        shapes_.push_back(std::move(s));
      }
      event_shape_.push_back(k);
    }
    return true;
  }

  // t: the script's time (the events' weights); key_time: when the frame plays (t / --speed)
  void add_frame(const Timeline& timeline, Real t, Real key_time, Real jaw_deg, const Matrix3X& simulated) {
    std::vector<Real> weights(shapes_.size(), 0.0);
    for (std::size_t e = 0; e < timeline.events.size(); ++e) weights[event_shape_[e]] += timeline.events[e].weight(t);
    const ShapeError err = shape_error(blend(relaxed_, shapes_, weights), simulated);
    squared_ += err.rms * err.rms;
    if (err.max > worst_) {
      worst_ = err.max;
      worst_time_ = t;
    }
    times_.push_back(key_time);
    weights_.insert(weights_.end(), weights.begin(), weights.end());
    jaw_.push_back(jaw_deg);
  }

  // writes the rig and its animation; the report line
  std::string write(const World& w, const std::string& path, const std::string& script) {
    nlohmann::json extras = {{"physface", rig_provenance(w)}};
    extras["physface"]["script"] = script;
    int jaw_node = -1;
    GltfDocument doc = rig_document(w, relaxed_, shapes_, extras, &jaw_node);
    GltfAnimation a;
    a.name = fs::path(script).stem().string();
    a.times = times_;
    if (!shapes_.empty()) a.weights.push_back({kFaceNode, weights_});
    if (jaw_node >= 0) {
      GltfAnimation::Rotations r{jaw_node, {}};
      for (Real deg : jaw_) r.values.emplace_back(Eigen::AngleAxisd(deg * std::acos(-1.0) / 180, w.model.jaw_axis.normalized()));
      a.rotations.push_back(std::move(r));
    }
    if (!a.weights.empty() || !a.rotations.empty()) doc.animations.push_back(std::move(a));
    if (Status s = write_glb(path, doc); !s) throw UsageError{s.message};
    std::ostringstream line;
    line << std::fixed << std::setprecision(4) << "the weight tracks over " << shapes_.size()
         << " baked targets fall from the simulated frames by RMS " << std::sqrt(squared_ / std::max<std::size_t>(1, times_.size()))
         << " cm, max " << worst_ << " cm (t = " << std::setprecision(2) << worst_time_ << " s)";
    return line.str();
  }

 private:
  Matrix3X relaxed_;
  std::vector<BakedShape> shapes_;
  std::vector<std::size_t> event_shape_;  // per timeline event: its target
  std::vector<Real> times_, weights_, jaw_;
  Real squared_ = 0, worst_ = 0, worst_time_ = 0;
};

}  // namespace

Runner add_animate(CLI::App& app) {
  auto* sub = app.add_subcommand("animate", "run an animation script and write its frames (video, PNGs or meshes)");
  auto args = std::make_shared<SceneArgs>();
  auto view = std::make_shared<ViewArgs>();
  auto script = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto meshes = std::make_shared<bool>(false);
  auto no_render = std::make_shared<bool>(false);
  auto fps = std::make_shared<double>(0.0);
  auto speed = std::make_shared<double>(1.0);
  auto dynamics = std::make_shared<std::string>("dynamic");
  args->add(sub);
  sub->add_option("--script", *script, "animation script (.toml)")->required();
  sub->add_option("-o,--output", *out,
                  "by extension, in any case: clip.mp4 (H.264), clip.avi (Motion JPEG), clip.gif (animated GIF), clip.glb "
                  "(glTF morph-weight animation over baked targets); DIR/ (a trailing slash, or an existing directory): PNG frames")
      ->required();
  sub->add_flag("--meshes", *meshes, "also write each frame's epidermis as OBJ (output must be a directory)");
  sub->add_flag("--no-render", *no_render, "write meshes only: no images, no GL context");
  sub->add_option("--fps", *fps,
                  "frames per second of the output, in (0, 240]; the clip lasts the script's time / --speed at any rate "
                  "(default: dynamic, one frame per frame_every steps of sim.dt, 10 for 0.02 and 5 steps; quasi-static, 25)");
  sub->add_option("--speed", *speed, "playback speed, in [0.01, 100]: 0.5 is slow motion at half speed, 2 twice as fast")
      ->capture_default_str();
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
    std::error_code ec;
    // a directory only when asked for one: `-o clip.gif` or `-o clip` must not become a directory
    const bool to_dir = (!out->empty() && out->back() == '/') || fs::is_directory(*out, ec);
    const bool to_video = !to_dir && (ext == ".mp4" || ext == ".avi" || ext == ".gif");
    const bool to_rig = !to_dir && ext == ".glb";
    if (!to_dir && !to_video && !to_rig)
      throw UsageError{*out + ": " + (ext.empty() ? std::string("no extension") : "'" + ext + "' is not a format animate writes") +
                       ": give clip.mp4, clip.avi, clip.gif or clip.glb, or a directory with a trailing slash (" +
                       (ext.empty() ? *out : std::string("frames")) + "/) for PNG frames"};
    if (to_rig) {
      if (*meshes) throw UsageError{*out + ": --meshes needs a directory as output"};
      check_output_directory(*out);
    } else if (to_video) {
      if (*meshes || *no_render) throw UsageError{*out + ": --meshes and --no-render need a directory as output"};
      const fs::path dir = fs::path(*out).has_parent_path() ? fs::path(*out).parent_path() : fs::path(".");
      if (!fs::is_directory(dir, ec)) throw UsageError{*out + ": the directory " + dir.string() + " does not exist"};
    } else if (fs::exists(fs::path(*out), ec) && !fs::is_directory(*out, ec)) {
      throw UsageError{*out + ": exists and is not a directory"};
    }
    const bool fps_given = *fps != 0;
    if (fps_given && !(*fps > 0 && *fps <= 240)) throw UsageError{"--fps must lie in (0, 240]"};
    if (!(*speed >= 0.01 && *speed <= 100)) throw UsageError{"--speed must lie in [0.01, 100]"};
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
    // the dynamic run's step count in checked form, against the scene's step budget
    if (*dynamics != "quasi-static") {
      const SimOptions& sim = w.scene.sim;
      if (const Real steps = sim.steps_for(timeline.duration); !(steps <= static_cast<Real>(sim.max_steps))) {
        std::ostringstream msg;
        msg << *script << ": script.duration " << timeline.duration << " at a step of " << sim.dt << " is " << steps
            << " steps, more than sim.max_steps = " << sim.max_steps << "; raise the dt, or raise sim.max_steps";
        throw UsageError{msg.str()};
      }
    }
    std::unique_ptr<RigRecorder> rig;
    if (to_rig) {
      rig = std::make_unique<RigRecorder>();
      std::string failure;
      if (!rig->bake(w, timeline, &failure)) {
        std::cerr << "physface: " << failure << "\n";
        return 3;
      }
    }
    if (!to_video && !to_rig) {  // created only once the script and the scene are known to be good
      fs::create_directories(*out, ec);
      if (ec || !fs::is_directory(*out)) throw UsageError{*out + ": cannot create the output directory"};
      if (access(out->c_str(), W_OK) != 0) throw UsageError{*out + ": the output directory is not writable"};
    }
    std::unique_ptr<FaceView> face;
    if (!*no_render && !to_rig) face = std::make_unique<FaceView>(w, *view);
    const FaceModel& m = w.model;
    const SimOptions& opt = w.scene.sim;
    // the output's frame rate: given, or the script's own cadence (dynamic) played in real time
    const double frame_period = timeline.frame_every * opt.substeps * opt.dt;  // simulated s per script frame
    const double out_fps = fps_given ? *fps : *dynamics == "quasi-static" ? 25.0 : 1.0 / frame_period;
    // the script's own cadence: a frame every frame_every steps, exactly
    const bool script_cadence = !fps_given && *speed == 1;
    std::unique_ptr<VideoSink> video;
    if (to_video) {
      Status s;
      video = VideoSink::open(*out, out_fps, face->options().width, face->options().height, &s);
      if (!video) throw UsageError{s.message};
    }
    SimState state = make_rest_state(m);
    SimScratch scratch = make_scratch(m);
    Controls controls;
    const auto n_steps = static_cast<std::int64_t>(std::llround(timeline.duration / opt.dt));
    // frame_every counts steps of the scene's sim.dt: a refined face, stepping at a fraction of it,
    // takes that many more steps per frame, so a script gives the same frames at any refinement
    const std::int64_t frame_every = static_cast<std::int64_t>(timeline.frame_every) * opt.substeps;
    int frames = 0;
    double sim_seconds = 0, draw_seconds = 0;
    // "; 31 frames at 10 frames/s play 3.1 s, real time" (or "slow motion x0.5")
    auto clip_account = [&](int n) {
      std::ostringstream o;
      o << std::fixed << std::setprecision(2) << "; " << n << " frames at " << out_fps << " frames/s play " << n / out_fps
        << " s, ";
      if (*speed == 1) o << "real time";
      else o << (*speed < 1 ? "slow motion x" : "fast motion x") << std::defaultfloat << *speed;
      return o.str();
    };
    auto write_frame = [&]() {
      const auto td = std::chrono::steady_clock::now();
      if (rig) {
        rig->add_frame(timeline, state.t, state.t / *speed, controls.jaw_deg, surface_positions(m, state));
        ++frames;
        return;
      }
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
      const auto n_frames = static_cast<std::int64_t>(std::floor(timeline.duration * out_fps / *speed + 1e-9)) + 1;
      StaticOptions so;
      so.tol_force = w.scene.equilibrium.static_tol_force;
      so.max_iterations = 20000;
      std::int64_t iterations = 0;
      for (std::int64_t f = 0; f < n_frames; ++f) {
        state.t = static_cast<Real>(f) * *speed / out_fps;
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
          if (video) video->abandon();  // no partial clip
          return 3;
        }
        write_frame();
      }
      if (video)
        if (Status s = video->close(); !s) throw UsageError{s.message};
      const std::string rig_line = rig ? rig->write(w, *out, *script) : "";
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (rig) std::cout << rig_line << "\n";
      std::cout << "animated " << timeline.duration << " s quasi-statically: " << frames << " frames at " << out_fps
                << " frames/s, each an equilibrium (" << iterations << " L-BFGS iterations), wrote "
                << (video ? video->description() : *out) << clip_account(frames) << std::fixed << std::setprecision(2)
                << "; wall " << wall << " s (solving " << sim_seconds << " s, frames " << draw_seconds << " s)\n";
      return 0;
    }
    // frame f shows simulated time f * speed / fps, at the nearest step (exact for the script's own
    // cadence; otherwise within dt / 2)
    std::int64_t next_frame = 0;
    auto frame_step = [&](std::int64_t f) {
      return script_cadence ? f * frame_every
                            : static_cast<std::int64_t>(std::llround(static_cast<double>(f) * *speed / (out_fps * opt.dt)));
    };
    auto last_progress = std::chrono::steady_clock::now();
    for (std::int64_t k = 0; k <= n_steps; ++k) {
      // a long run says how far it is, every 10 s of wall time, as the settles do
      if (k % 256 == 0) {
        const auto now = std::chrono::steady_clock::now();
        if (now - last_progress >= std::chrono::seconds(10)) {
          std::cerr << "physface: animating: t = " << state.t << " of " << timeline.duration << " s, " << k << " of " << n_steps
                    << " steps, " << frames << " frames, "
                    << std::lround(std::chrono::duration<double>(now - t0).count()) << " s" << std::endl;
          last_progress = now;
        }
      }
      // the controls follow the script at every step; the physics takes them from there
      if (Status s = resolve_controls(w.rig, w.facs, timeline.at(state.t), &controls); !s) throw UsageError{s.message};
      apply_controls(m, w.rig, controls, state);
      if (frame_step(next_frame) == k) {
        const WatchdogReport report = check_state(m, opt, w.scene.watchdog, state);
        if (!report.ok) {
          std::cerr << "physface: " << watchdog_message(m, opt, state, report) << " (frame " << frames << ")\n";
          if (video) video->abandon();  // no partial clip
          return 3;
        }
        while (frame_step(next_frame) == k) {  // a rate finer than dt repeats the step's frame
          write_frame();
          ++next_frame;
        }
      }
      if (k == n_steps) break;
      const auto ts = std::chrono::steady_clock::now();
      step(m, opt, state, scratch);
      sim_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
    }
    if (video)
      if (Status s = video->close(); !s) throw UsageError{s.message};
    const std::string rig_line = rig ? rig->write(w, *out, *script) + " (dynamic frames lag the script's weights)" : "";
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (rig) std::cout << rig_line << "\n";
    std::cout << "animated " << timeline.duration << " s of simulated time in " << n_steps << " steps ("
              << std::fixed << std::setprecision(0) << n_steps / std::max(sim_seconds, 1e-9) << " steps/s), wrote "
              << frames << " frames to " << (video ? video->description() : *out) << clip_account(frames) << std::setprecision(2)
              << "; wall " << wall << " s (simulation " << sim_seconds << " s, frames " << draw_seconds << " s)\n";
    return 0;
  };
}

}  // namespace physface
