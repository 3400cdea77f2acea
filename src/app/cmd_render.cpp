// render, batch and demo: settle, then draw Gouraud-shaded stills off-screen.
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>

#include "app/commands.h"
#include "app/output_files.h"
#include "app/face_view.h"
#include "physface/io/batch_io.h"
#include "physface/io/image_io.h"
#include "physface/io/mesh_io.h"
#include "physface/render/camera.h"
#include "physface/render/contact_sheet.h"

namespace physface {

namespace fs = std::filesystem;

namespace {

void add_view_args(CLI::App* sub, ViewArgs* v) {
  sub->add_option("--view", v->view, "frontal | oblique | AZ,EL (degrees)")->capture_default_str();
  sub->add_option("--size", v->size, "image size WxH")->capture_default_str();
  sub->add_option("--supersample", v->supersample, "anti-aliasing: render k x k larger and filter down (1..4)")
      ->capture_default_str();
  sub->add_option("--debug", v->debug, "none | wireframe | layers | muscles | strain")->capture_default_str();
}

void check_png_path(const std::string& path) {
  check_output_directory(path);
  if (fs::path(path).extension() != ".png") throw UsageError{path + ": stills are written as .png"};
}

// settles and reports a failure in one line; false if it did not settle
bool settle_or_report(const World& w, const ControlRequest& req, const std::string& what, SettleResult* r) {
  if (Status s = settle(w, req, r, progress_every(10.0, std::cerr, w), static_progress_every(10.0, std::cerr, w)); !s)
    throw UsageError{s.message};
  // a failure is one line: the static solve's fallback, if any, goes into it
  const std::string after = r->note.empty() ? "" : " (" + r->note + ")";
  if (!r->summary.usable()) {
    std::cerr << "physface: " << what << ": " << r->summary.message << after << "\n";
    return false;
  }
  if (Index bad = first_inverted_element(w.model, r->state); bad >= 0) {
    std::cerr << "physface: " << what << ": " << describe_element(w.model, bad)
              << " is inverted at equilibrium; not writing it. Lower the contractions or raise the volume stiffness" << after << "\n";
    return false;
  }
  if (!r->note.empty()) std::cerr << "physface: " << what << ": " << r->note << "\n";
  return true;
}

std::string fmt_seconds(double s) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(2) << s << " s";
  return o.str();
}

}  // namespace

Runner add_render(CLI::App& app) {
  auto* sub = app.add_subcommand("render", "settle under the controls, then draw one Gouraud-shaded still");
  auto args = std::make_shared<SceneArgs>();
  auto controls = std::make_shared<ControlArgs>();
  auto view = std::make_shared<ViewArgs>();
  auto out = std::make_shared<std::string>();
  auto mesh_out = std::make_shared<std::string>();
  args->add(sub);
  controls->add(sub);
  add_view_args(sub, view.get());
  sub->add_option("-o,--output", *out, "output PNG")->required();
  sub->add_option("--mesh-out", *mesh_out, "also write the settled epidermis (.obj, .ply, .stl)");
  return [=] {
    check_png_path(*out);
    if (!mesh_out->empty()) {
      check_output_path(*mesh_out);  // before the settle and the PNG: a bad --mesh-out leaves nothing
      check_distinct_outputs(*out, *mesh_out, "--mesh-out");
    }
    const ControlRequest request = controls->request();
    World w;
    load_world_or_throw(*args, &w);
    print_warnings(w);
    FaceView face(w, *view);
    SettleResult r;
    if (!settle_or_report(w, request, "render", &r)) return 3;
    Image image;
    if (Status s = face.draw(r.state, r.controls, &image); !s) throw UsageError{s.message};
    if (Status s = write_png(*out, image); !s) throw UsageError{s.message};
    if (!mesh_out->empty())
      if (Status s = write_mesh(*mesh_out, surface_positions(w.model, r.state), w.model.surface.triangles); !s)
        throw UsageError{s.message};
    std::cout << "settled in " << settle_work(r) << " (" << fmt_seconds(r.summary.wall_seconds) << "), wrote "
              << *out << (mesh_out->empty() ? "" : " and " + *mesh_out) << "\n";
    return 0;
  };
}

Runner add_batch(CLI::App& app) {
  auto* sub = app.add_subcommand("batch", "render many stills listed in a TOML file ([[still]] name, controls, view)");
  auto args = std::make_shared<SceneArgs>();
  auto view = std::make_shared<ViewArgs>();
  auto file = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto shard = std::make_shared<std::string>("1/1");
  auto jobs = std::make_shared<int>(1);
  args->add(sub);
  add_view_args(sub, view.get());
  sub->add_option("FILE", *file, "batch file")->required();
  sub->add_option("-o,--output", *out, "output directory (must exist)")->required();
  sub->add_option("--shard", *shard, "K/N: render only entries K, K+N, K+2N, ... (1-based)")->capture_default_str();
  sub->add_option("--jobs", *jobs, "parallel workers on this machine")->capture_default_str();
  return [=] {
    int k = 0, n = 0;
    char slash = 0, extra = 0;
    if (std::sscanf(shard->c_str(), "%d%c%d%c", &k, &slash, &n, &extra) != 3 || slash != '/' || n < 1 || k < 1 || k > n)
      throw UsageError{"--shard '" + *shard + "': expected K/N with 1 <= K <= N"};
    if (*jobs < 1 || *jobs > 64) throw UsageError{"--jobs " + std::to_string(*jobs) + ": must lie in 1..64"};
    std::error_code ec;
    if (!fs::is_directory(*out, ec)) throw UsageError{*out + ": the output directory does not exist"};
    if (access(out->c_str(), W_OK) != 0) throw UsageError{*out + ": the output directory is not writable"};
    if (!fs::exists(*file, ec)) throw UsageError{*file + ": no such batch file"};
    std::vector<BatchStill> all;
    if (Status st = load_batch(*file, view->view, &all); !st) throw UsageError{st.message};
    World w;
    load_world_or_throw(*args, &w);
    print_warnings(w);
    // validate every entry before any work, so a typo fails the whole batch at once
    for (const auto& s : all) {
      Controls c;
      if (Status st = resolve_controls(w.rig, w.facs, s.request, &c); !st)
        throw UsageError{*file + ": still '" + s.name + "': " + st.message};
      Status vs;
      camera_preset(s.view, Vec3::Zero(), 1.0, &vs);
      if (!vs) throw UsageError{*file + ": still '" + s.name + "': view: " + vs.message};
    }
    // the output directory must take files (a probe, removed again): /proc is a directory that
    // root may "write" but where no file can be made
    {
      const fs::path probe = fs::path(*out) / (".physface-probe-" + std::to_string(getpid()));
      std::FILE* f = std::fopen(probe.c_str(), "wb");
      if (!f) throw UsageError{*out + ": cannot create files in the output directory"};
      std::fclose(f);
      fs::remove(probe, ec);
    }
    std::vector<const BatchStill*> mine;
    for (std::size_t i = 0; i < all.size(); ++i)
      if (static_cast<int>(i % n) == k - 1) mine.push_back(&all[i]);
    std::atomic<std::size_t> next{0}, done{0};
    std::atomic<int> failures{0};
    std::mutex io;
    const bool tty = isatty(STDERR_FILENO);
    auto worker = [&] {
      FaceView face(w, *view);
      for (;;) {
        const std::size_t i = next++;
        if (i >= mine.size()) break;
        const BatchStill& s = *mine[i];
        SettleResult r;
        bool ok = settle_or_report(w, s.request, s.name, &r);
        Image image;
        if (ok) {
          Status st = face.set_view(s.view);
          if (st) st = face.draw(r.state, r.controls, &image);
          if (st) st = write_png((fs::path(*out) / (s.name + ".png")).string(), image);
          if (!st) {
            std::lock_guard<std::mutex> lock(io);
            std::cerr << "physface: " << s.name << ": " << st.message << "\n";
            ok = false;
          }
        }
        if (!ok) ++failures;
        const std::size_t d = ++done;
        std::lock_guard<std::mutex> lock(io);
        if (tty) {
          const int width = 30, filled = static_cast<int>(width * d / mine.size());
          std::cerr << "\r[" << std::string(filled, '#') << std::string(width - filled, ' ') << "] " << d << "/"
                    << mine.size() << " " << s.name << std::string(12, ' ') << std::flush;
        }
      }
    };
    std::vector<std::thread> threads;
    const int n_jobs = std::min<int>(*jobs, std::max<std::size_t>(mine.size(), 1));
    for (int j = 1; j < n_jobs; ++j) threads.emplace_back(worker);
    worker();
    for (auto& t : threads) t.join();
    if (tty) std::cerr << "\n";
    std::cout << "rendered " << (mine.size() - failures) << " of " << mine.size() << " stills (shard " << k << "/" << n
              << " of " << all.size() << ") into " << *out << "\n";
    return failures ? 3 : 0;
  };
}

Runner add_demo(CLI::App& app) {
  auto* sub = app.add_subcommand("demo", "the main job: the default face relaxed, jaw rotated, six expressions, contact sheet");
  auto out = std::make_shared<std::string>("out");
  auto args = std::make_shared<SceneArgs>();
  auto view = std::make_shared<ViewArgs>();
  args->add(sub);
  sub->add_option("-o,--output", *out, "output directory (created if missing)")->capture_default_str();
  sub->add_option("--size", view->size, "image size WxH of each still")->capture_default_str();
  return [=] {
    const auto t0 = std::chrono::steady_clock::now();
    std::error_code ec;
    fs::create_directories(*out, ec);
    if (ec || !fs::is_directory(*out)) throw UsageError{*out + ": cannot create the output directory"};
    if (access(out->c_str(), W_OK) != 0) throw UsageError{*out + ": the output directory is not writable"};
    World w;
    load_world_or_throw(*args, &w);
    print_warnings(w);
    std::cout << "built '" << w.scene.name << "': " << w.model.n_nodes << " nodes, " << w.model.n_springs << " springs, "
              << w.model.volumes.size() << " volume elements, " << w.rig.n_muscles() << " muscles ("
              << fmt_seconds(w.build_seconds) << ")\n";
    const auto tr = std::chrono::steady_clock::now();
    FaceView face(w, *view);
    std::cout << "renderer: " << face.renderer().description() << " ("
              << fmt_seconds(std::chrono::duration<double>(std::chrono::steady_clock::now() - tr).count()) << ")\n";
    // the paper's Fig. 6: relaxed (oblique, frontal), jaw rotated, then the six expressions
    struct Shot { std::string file, caption, view; ControlRequest request; };
    std::vector<Shot> shots;
    shots.push_back({"relaxed_oblique", "(a) relaxed, oblique", "oblique", {}});
    shots.push_back({"relaxed_frontal", "(b) relaxed, frontal", "frontal", {}});
    {
      ControlRequest r;
      r.jaw_deg = 14.0;
      shots.push_back({"jaw_rotated", "(c) jaw rotated 14 deg", "frontal", r});
    }
    const char* letters = "defghi";
    int li = 0;
    for (const char* e : {"happiness", "sadness", "surprise", "anger", "fear", "disgust"}) {
      if (!w.facs.find_expression(e)) continue;
      ControlRequest r;
      r.expressions.push_back({e, 1.0});
      shots.push_back({e, std::string("(") + letters[li++] + ") " + e, "frontal", r});
    }
    std::vector<Image> tiles;
    std::vector<std::string> captions;
    int failures = 0;
    for (const auto& shot : shots) {
      SettleResult r;
      const auto ts = std::chrono::steady_clock::now();
      if (!settle_or_report(w, shot.request, shot.file, &r)) {
        ++failures;
        continue;
      }
      const double sim_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
      const auto tdraw = std::chrono::steady_clock::now();
      Image image;
      Status st = face.set_view(shot.view);
      if (st) st = face.draw(r.state, r.controls, &image);
      const std::string path = (fs::path(*out) / (shot.file + ".png")).string();
      if (st) st = write_png(path, image);
      if (!st) throw UsageError{st.message};
      const double draw_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - tdraw).count();
      std::cout << "  " << std::left << std::setw(16) << shot.file << std::right << " settled in " << std::setw(5)
                << settle_work(r) << " (" << fmt_seconds(sim_s) << "), drawn and written in "
                << fmt_seconds(draw_s) << " -> " << path << "\n";
      tiles.push_back(std::move(image));
      captions.push_back(shot.caption);
    }
    if (!tiles.empty()) {
      const std::string sheet = (fs::path(*out) / "contact_sheet.png").string();
      if (Status st = write_png(sheet, compose_contact_sheet(tiles, captions, 3)); !st) throw UsageError{st.message};
      std::cout << "  contact sheet (Fig. 6 layout) -> " << sheet << "\n";
    }
    std::cout << "demo finished in "
              << fmt_seconds(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()) << "\n";
    return failures ? 3 : 0;
  };
}

}  // namespace physface
