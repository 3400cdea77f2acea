#include "app/bench_analysis.h"

#include <benchmark/benchmark.h>

#include <chrono>
#include <iomanip>
#include <memory>
#include <sstream>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "app/analysis_model.h"
#include "app/commands.h"
#include "app/output_files.h"
#include "physface/facs/timeline.h"

namespace physface {

namespace {

struct Sequence {
  World world;
  Makeup makeup;
  AnalysisView view;
  std::vector<cv::Mat> frames;  // played forwards then backwards, so every step is to a neighbour
  std::vector<FeatureContour> initial;
  FeatureResponse response;
  ResponseSampling sampling;
};

std::unique_ptr<Sequence> make_sequence(int n) {
  auto q = std::make_unique<Sequence>();
  SceneArgs args;
  load_world_or_throw(args, &q->world);
  if (Status s = make_makeup(q->world, &q->makeup); !s) throw UsageError{s.message};
  q->view = default_analysis_view(q->world, 256, 256);
  const Eigen::Vector2d centre = head_centre(q->world, q->view);
  AnalysisRenderer renderer(q->world, &q->makeup, q->view, 2);
  ControlRequest req;
  req.expressions.push_back({"happiness", 1.0});
  Controls apex;
  if (Status s = resolve_controls(q->world.rig, q->world.facs, req, &apex); !s) throw UsageError{s.message};
  SimState state = make_rest_state(q->world.model);
  q->initial = project_outlines(q->world, q->makeup, q->view, state);
  for (int k = 0; k < n; ++k) {
    const Real f = 0.5 - 0.5 * std::cos(3.14159265358979323846 * k / (n - 1));  // relaxed -> apex
    Controls c = apex;
    for (Real& v : c.contraction) v *= f;
    c.jaw_deg *= f;
    settle_static(q->world, c, &state);
    cv::Mat grey;
    if (Status s = render_synthetic_frame(renderer, q->view, state, c, head_path(k, n, 5.0, 0.0), centre, 0, 5.0,
                                          1000u + static_cast<unsigned>(k), &grey);
        !s)
      throw UsageError{s.message};
    q->frames.push_back(grey);
  }
  for (int k = n - 2; k >= 1; --k) q->frames.push_back(q->frames[static_cast<std::size_t>(k)]);
  q->sampling = response_sampling(q->world, q->makeup, q->view);
  if (Status s = build_feature_response(q->world, q->makeup, q->view, q->sampling, &q->response); !s)
    throw UsageError{s.message};
  return q;
}

struct Row {
  std::string what;
  double fps = 0, ms = 0;
  double snake_steps = 0;
};

}  // namespace

std::string run_analysis_bench(bool quick, const std::string& out_dir) {
  Eigen::setNbThreads(1);
  std::cerr << "analysis bench: rendering the sequence and the model's response...\n";
  const std::unique_ptr<Sequence> seq = make_sequence(16);
  const Sequence* q = seq.get();
  std::vector<Row> rows;
  rows.reserve(8);
  enum class Stage { potential, track_paper, track, estimate, full };
  auto reg = [&](const std::string& name, const std::string& what, Stage stage) {
    Row* row = &rows.emplace_back(Row{what});
    benchmark::RegisterBenchmark(("analysis/" + name).c_str(), [q, row, stage](benchmark::State& st) {
      TrackerOptions to;
      to.snake.tolerance = kAnalyzeSnakeTolerance;
      if (stage == Stage::track_paper) {
        // T&W90 §6.4: start from the previous equilibrium, stop when no node moves more than the
        // tolerance in a step (capped at the same step budget as ours)
        to.predict_motion = false;
        to.normal_check_every = 0;
      }
      FeatureTracker tracker;
      if (Status s = tracker.init(q->initial, 256, 256, to); !s) {
        st.SkipWithError(s.message.c_str());
        return;
      }
      EstimatorOptions eo;
      eo.sparsity = 0.04;
      eo.rule_ties = default_rule_ties(q->world);
      eo.model_ties = facs_model_ties(q->world);
      eo.model_held = muscles_outside_expressions(q->world);
      ModelEstimator model_est(q->response, eo);
      RuleEstimator rule_est(q->response, eo);
      RefineOptions ro;
      ModelRefiner refine_model(q->world, q->makeup, q->view, q->sampling, ro),
          refine_rules(q->world, q->makeup, q->view, q->sampling, ro);
      // frame 0 calibrates (not timed)
      if (TrackSummary ts = tracker.track(q->frames[0]); !ts.status) {
        st.SkipWithError(ts.status.message.c_str());
        return;
      }
      model_est.calibrate(tracker.contours());
      rule_est.calibrate(tracker.contours());
      std::size_t k = 1;
      long steps = 0;
      Potential p;
      const auto t0 = std::chrono::steady_clock::now();
      for (auto _ : st) {
        const cv::Mat& frame = q->frames[k];
        k = k + 1 < q->frames.size() ? k + 1 : 0;
        if (stage == Stage::potential) {
          compute_potential(frame, PotentialOptions{}, &p);
          benchmark::DoNotOptimize(p);
          continue;
        }
        const TrackSummary ts = tracker.track(frame);
        steps += ts.iterations;
        if (stage == Stage::track || stage == Stage::track_paper) continue;
        const std::vector<FeatureContour> cs = tracker.contours();
        ContractionEstimate em = model_est.estimate(cs), er = rule_est.estimate(cs);
        if (stage == Stage::full) {
          em = refine_model.refine([&](const LocalModel& lm) { return model_est.estimate(cs, &lm); }, em);
          er = refine_rules.refine([&](const LocalModel& lm) { return rule_est.estimate(cs, &lm); }, er);
        }
        benchmark::DoNotOptimize(em.values.data());
        benchmark::DoNotOptimize(er.values.data());
      }
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double n = static_cast<double>(st.iterations());
      row->fps = n / secs;
      row->ms = 1e3 * secs / n;
      row->snake_steps = static_cast<double>(steps) / n;
      st.counters["frames/s"] = benchmark::Counter(n, benchmark::Counter::kIsRate);
    });
  };
  reg("potential", "potential only (§6.5 filter)", Stage::potential);
  reg("track_paper", "tracking, the paper's procedure (baseline)", Stage::track_paper);
  reg("track", "tracking (potential + snakes), physface", Stage::track);
  reg("track_estimate", "tracking + both estimators (response table)", Stage::estimate);
  reg("full", "tracking + both estimators + 2 model refinements", Stage::full);
  std::string min_time = quick ? "--benchmark_min_time=0.3" : "--benchmark_min_time=3";
  std::vector<char*> argv_b{const_cast<char*>("physface-bench"), min_time.data()};
  int argc_b = static_cast<int>(argv_b.size());
  benchmark::Initialize(&argc_b, argv_b.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::ClearRegisteredBenchmarks();
  Index nodes = 0;
  {
    FeatureTracker t;
    if (t.init(q->initial, 256, 256, TrackerOptions{})) nodes = t.snakes().n_nodes();
  }
  const double baseline = rows[1].fps;
  std::ostringstream md;
  md << "Facial analysis at 256x256, " << q->initial.size() << " contours (" << nodes
     << " snake nodes), happiness with noise 5 and head translation 5 px:\n\n"
     << "| stage | frames/s | ms per frame | snake steps per frame | vs the paper's tracking | vs 30 frames/s |\n"
     << "|---|---:|---:|---:|---:|---:|\n";
  for (const Row& r : rows)
    md << "| " << r.what << " | " << std::fixed << std::setprecision(1) << r.fps << " | " << std::setprecision(2) << r.ms
       << " | " << std::setprecision(0) << r.snake_steps << " | " << std::setprecision(2) << r.fps / baseline << "x | "
       << r.fps / 30.0 << "x |\n";
  if (!out_dir.empty()) {
    write_text_file_or_throw(out_dir + "/analysis.md", md.str());
    nlohmann::json j = nlohmann::json::array();
    for (const Row& r : rows)
      j.push_back({{"stage", r.what}, {"fps", r.fps}, {"ms_per_frame", r.ms}, {"snake_steps_per_frame", r.snake_steps}});
    write_text_file_or_throw(out_dir + "/analysis.json", j.dump(2) + "\n");
  }
  return md.str();
}

}  // namespace physface
