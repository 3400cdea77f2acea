// physface bench: solver speed with Google Benchmark, reported as steps/s and ns per spring
// evaluation, next to a deliberately plain reference RK2 measured in the same run.
#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <thread>

#include "plain_reference.h"
#include "app/commands.h"
#include "app/bench_accuracy.h"
#include "app/bench_equilibrium.h"
#include "app/bench_extreme.h"
#include "app/bench_speed.h"
#include "app/bench_analysis.h"
#include "app/face_view.h"
#include "app/output_files.h"
#include "physface/sim/forces.h"

namespace physface {

namespace {

struct BenchCase {
  std::string name;
  World world;
};

// the first "model name" of /proc/cpuinfo, or "unknown CPU"
std::string cpu_model() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  for (std::string line; std::getline(cpuinfo, line);)
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos && colon + 2 <= line.size()) return line.substr(colon + 2);
    }
  return "unknown CPU";
}

// summary.md's opening: what ran, when and on what (the figures depend on all of it)
std::string summary_header(const std::string& suite, bool quick) {
  const std::time_t now = std::time(nullptr);
  char when[32];
  std::strftime(when, sizeof when, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  std::ostringstream o;
  o << "# physface bench --suite " << suite << (quick ? " --quick" : "") << "\n\n"
    << "Run " << when << " on " << cpu_model() << " (" << std::thread::hardware_concurrency()
    << " hardware threads); force kernels " << force_kernel_isa() << "; compiled by g++ " << __VERSION__
#ifdef NDEBUG
    << " (optimised build)"
#else
    << " (debug build: not representative)"
#endif
    << ". Each suite's tables follow, as in its own .md file.\n\n";
  return o.str();
}

}  // namespace

Runner add_bench(CLI::App& app) {
  auto* sub = app.add_subcommand("bench", "measure solver speed (RK2 steps/s, ns per spring evaluation)");
  auto quick = std::make_shared<bool>(false);
  auto scenes = std::make_shared<std::vector<std::string>>(std::vector<std::string>{"lattice", "patch", "face"});
  auto out = std::make_shared<std::string>();
  sub->add_flag("--quick", *quick, "short runs (smoke test, < 1 minute)");
  sub->add_option("--scenes", *scenes, "scenes to measure")->capture_default_str();
  sub->add_option("-o,--output", *out,
                  "directory for the results (created if missing; written complete when the run ends, or not at all)");
  auto render = std::make_shared<bool>(true);
  auto suite = std::make_shared<std::string>("speed");
  sub->add_option("--suite", *suite, "speed | work-precision | stability | extreme | scaling | peers | equilibrium | analysis | all")
      ->capture_default_str();
  sub->add_flag("--render,!--no-render", *render, "also measure frames/s of the default face at 512x512");
  return [quick, scenes, out, render, suite] {
    const std::vector<std::string> suites{"speed", "work-precision", "stability", "extreme", "scaling", "peers", "equilibrium", "analysis", "all"};
    if (std::find(suites.begin(), suites.end(), *suite) == suites.end())
      throw UsageError{"--suite '" + *suite + "': expected speed, work-precision, stability, extreme, scaling, peers, equilibrium, analysis or all"};
    if (*suite != "speed" && *suite != "analysis" && out->empty())
      throw UsageError{"--suite " + *suite + " needs -o DIR for its CSV and tables"};
    // every file goes into a staging directory next to DIR, checked before anything runs (a run can
    // take minutes) and moved into DIR when the run has finished: an error leaves DIR as it was
    std::unique_ptr<StagedDirectory> stage;
    if (!out->empty()) stage = std::make_unique<StagedDirectory>(*out);
    const std::string dir = stage ? stage->staging_dir() : std::string();
    std::string summary = summary_header(*suite, *quick);
    auto report = [&](const std::string& md) {
      std::cout << md;
      summary += md;
    };
    auto finish = [&] {
      if (!stage) return 0;
      write_text_file_or_throw(dir + "/summary.md", summary);
      stage->commit();
      std::cout << "wrote the results into " << stage->final_dir() << "\n";
      return 0;
    };
    if (*suite == "analysis") {
      report("\n## Facial analysis\n\n" + run_analysis_bench(*quick, dir));
      return finish();
    }
    if (*suite != "speed") {
      auto wanted = [&](const char* name) { return *suite == name || *suite == "all"; };
      AccuracyOptions a;
      a.quick = *quick;
      a.out_dir = dir;
      a.scenes = *scenes;
      SpeedOptions sp;
      sp.quick = *quick;
      sp.out_dir = dir;
      sp.max_refine = *quick ? 2 : 3;
      ExtremeOptions ex;
      ex.quick = *quick;
      ex.out_dir = dir;
      if (wanted("work-precision")) report(run_work_precision(a));
      if (wanted("stability")) report(run_stability_map(a));
      if (wanted("extreme")) report(run_extreme_cases(ex));
      if (wanted("scaling")) report(run_scaling(sp));
      if (wanted("peers")) report(run_peers(sp));
      if (wanted("equilibrium")) {
        EquilibriumBenchOptions eb;
        eb.quick = *quick;
        eb.out_dir = dir;
        report(run_equilibrium_bench(eb));
      }
      if (wanted("analysis")) report("\n## Facial analysis\n\n" + run_analysis_bench(*quick, dir));
      if (*suite != "all") return finish();
    }
    std::vector<std::unique_ptr<BenchCase>> cases;
    for (const auto& s : *scenes) {
      auto c = std::make_unique<BenchCase>();
      c->name = s;
      SceneArgs a;
      a.scene = s;
      load_world_or_throw(a, &c->world);
      cases.push_back(std::move(c));
    }
    struct Row { std::string scene, method; double steps_per_s = 0, ns_per_spring = 0; Index springs = 0; };
    std::vector<Row> rows;
    rows.reserve(2 * cases.size());  // benchmarks keep pointers to their rows
    for (auto& c : cases) {
      const FaceModel& m = c->world.model;
      SimOptions opt = c->world.scene.sim;
      opt.integrator = Integrator::rk2_midpoint;
      auto* row = &rows.emplace_back(Row{c->name, "physface rk2", 0, 0, m.n_springs});
      benchmark::RegisterBenchmark(("rk2/" + c->name).c_str(), [&m, opt, row](benchmark::State& st) {
        OneCpu pin;  // the same CPU as the reference (see OneCpu)
        SimState s = make_rest_state(m);
        // a non-trivial state: small deterministic displacement of every mobile node
        for (Index n : m.mobile_nodes) s.x.col(n) += 0.01 * Vec3(std::sin(n), std::cos(1.3 * n), std::sin(0.7 * n));
        SimScratch scr = make_scratch(m);
        const auto t0 = std::chrono::steady_clock::now();
        for (auto _ : st) step(m, opt, s, scr);
        const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        benchmark::DoNotOptimize(s.x.data());
        st.counters["steps/s"] = benchmark::Counter(static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
        st.counters["ns/spring"] = benchmark::Counter(static_cast<double>(st.iterations()) * 2 * m.n_springs,
                                                      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
        row->steps_per_s = static_cast<double>(st.iterations()) / secs;
        row->ns_per_spring = secs * 1e9 / (static_cast<double>(st.iterations()) * 2 * m.n_springs);
      });
      auto* ref_row = &rows.emplace_back(Row{c->name, "plain reference rk2", 0, 0, m.n_springs});
      benchmark::RegisterBenchmark(("reference_rk2/" + c->name).c_str(), [&m, opt, ref_row](benchmark::State& st) {
        OneCpu pin;
        ReferenceRk2 ref(m);
        const auto t0 = std::chrono::steady_clock::now();
        for (auto _ : st) ref.step(opt.dt);
        const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        benchmark::DoNotOptimize(ref.checksum());
        st.counters["steps/s"] = benchmark::Counter(static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
        st.counters["ns/spring"] = benchmark::Counter(static_cast<double>(st.iterations()) * 2 * m.n_springs,
                                                      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
        ref_row->steps_per_s = static_cast<double>(st.iterations()) / secs;
        ref_row->ns_per_spring = secs * 1e9 / (static_cast<double>(st.iterations()) * 2 * m.n_springs);
      });
    }
    // frames per second on the default face at 512x512: render only, and 5 RK2 steps + render
    struct RenderRow { std::string what; double fps = 0; };
    std::vector<RenderRow> render_rows;
    render_rows.reserve(2);
    std::unique_ptr<World> face_world;
    std::unique_ptr<FaceView> face_view;
    if (*render) {
      face_world = std::make_unique<World>();
      SceneArgs a;
      load_world_or_throw(a, face_world.get());
      face_view = std::make_unique<FaceView>(*face_world, ViewArgs{});
      for (int steps : {0, 5}) {
        auto* row = &render_rows.emplace_back(RenderRow{steps ? "5 RK2 steps + render" : "render only", 0});
        const World* fw = face_world.get();
        FaceView* fv = face_view.get();
        benchmark::RegisterBenchmark((std::string("frame/") + (steps ? "step5_render" : "render")).c_str(),
                                     [fw, fv, steps, row](benchmark::State& st) {
          SimState s = make_rest_state(fw->model);
          SimScratch scr = make_scratch(fw->model);
          Controls c;
          c.contraction.assign(fw->rig.n_muscles(), 0.3);
          apply_controls(fw->model, fw->rig, c, s);
          Image image;
          const auto t0 = std::chrono::steady_clock::now();
          for (auto _ : st) {
            for (int k = 0; k < steps; ++k) step(fw->model, fw->scene.sim, s, scr);
            if (!fv->draw(s, c, &image)) st.SkipWithError("render failed");
          }
          const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          row->fps = static_cast<double>(st.iterations()) / secs;
          st.counters["frames/s"] = benchmark::Counter(static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
        });
      }
    }
    std::string min_time = *quick ? "--benchmark_min_time=0.2" : "--benchmark_min_time=2";
    std::vector<char*> argv_b{const_cast<char*>("physface-bench"), min_time.data()};
    int argc_b = static_cast<int>(argv_b.size());
    benchmark::Initialize(&argc_b, argv_b.data());
    // an explicit reporter: Google Benchmark 1.7's default one crashes on a second run in the same
    // process (`--suite all` runs the analysis benchmarks first)
    benchmark::ConsoleReporter reporter;
    benchmark::RunSpecifiedBenchmarks(&reporter);
    benchmark::ClearRegisteredBenchmarks();
    std::ostringstream md;
    md << "| scene | springs | method | RK2 steps/s | ns per spring evaluation | speed vs plain reference |\n"
       << "|---|---:|---|---:|---:|---:|\n";
    for (std::size_t i = 0; i + 1 < rows.size(); i += 2) {
      for (int k = 0; k < 2; ++k) {
        const Row& r = rows[i + k];
        md << "| " << r.scene << " | " << r.springs << " | " << r.method << " | " << std::fixed << std::setprecision(0)
           << r.steps_per_s << " | " << std::setprecision(2) << r.ns_per_spring << " | " << std::setprecision(2)
           << r.steps_per_s / rows[i + 1].steps_per_s << "x |\n";
      }
    }
    if (!render_rows.empty()) {
      md << "\n| default face, 512x512, supersample 2 | frames/s |\n|---|---:|\n";
      for (const auto& r : render_rows) md << "| " << r.what << " | " << std::fixed << std::setprecision(1) << r.fps << " |\n";
    }
    report("\n## Solver speed against the plain reference, renderer frames/s\n\n" + md.str());
    if (stage) {
      write_text_file_or_throw(dir + "/results.md", md.str());
      nlohmann::json j = nlohmann::json::array();
      for (const auto& r : rows)
        j.push_back({{"scene", r.scene}, {"method", r.method}, {"springs", r.springs}, {"steps_per_s", r.steps_per_s},
                     {"ns_per_spring", r.ns_per_spring}});
      write_text_file_or_throw(dir + "/results.json", j.dump(2) + "\n");
    }
    return finish();
  };
}

}  // namespace physface
