// Scaling and peers suites. Every figure is a rate measured in this run: a solver is stepped for
// at least `min_seconds` of wall time, three times, and the best rate is kept (the machine is
// shared; other load only ever slows a run down). Ratios compare rates from the same run.
#include "app/bench_speed.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <filesystem>
#include <functional>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <utility>

#include "app/gnuplot.h"
#include "app/output_files.h"
#include "bullet_baseline.h"
#include "physface/app/session.h"
#include "plain_reference.h"
#include "precision.h"

namespace physface {

namespace fs = std::filesystem;

namespace {
int chosen_cpu() {
  static const int cpu = [] {
#ifdef _OPENMP
#pragma omp parallel num_threads(2)
    {
    }  // the helper thread exists (with the full CPU mask) before anything is pinned
#endif
    return sched_getcpu();
  }();
  return cpu;
}
}  // namespace

OneCpu::OneCpu() : OneCpu(chosen_cpu()) {}
OneCpu::OneCpu(int cpu) {
  if (cpu < 0 || sched_getaffinity(0, sizeof(saved_), &saved_) != 0 || !CPU_ISSET(cpu, &saved_)) return;
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(cpu, &one);
  pinned_ = sched_setaffinity(0, sizeof(one), &one) == 0;
}
OneCpu::~OneCpu() {
  if (pinned_) sched_setaffinity(0, sizeof(saved_), &saved_);
}
int OneCpu::cpu() { return chosen_cpu(); }
std::vector<int> OneCpu::available(int limit) {
  chosen_cpu();  // the helper thread exists before anything is pinned
  std::vector<int> cpus;
  cpu_set_t mask;
  if (sched_getaffinity(0, sizeof(mask), &mask) != 0) return cpus;
  for (int c = 0; c < CPU_SETSIZE && static_cast<int>(cpus.size()) < limit; ++c)
    if (CPU_ISSET(c, &mask)) cpus.push_back(c);
  return cpus;
}

namespace {

using Clock = std::chrono::steady_clock;

// best steps/s of `repeats` runs of at least min_seconds each (after one warm-up step)
double rate(const std::function<void()>& one_step, double min_seconds, int repeats = 3) {
  one_step();
  double best = 0;
  for (int r = 0; r < repeats; ++r) {
    std::int64_t steps = 0;
    const auto t0 = Clock::now();
    double secs = 0;
    do {
      one_step();
      ++steps;
      secs = std::chrono::duration<double>(Clock::now() - t0).count();
    } while (secs < min_seconds);
    best = std::max(best, static_cast<double>(steps) / secs);
  }
  return best;
}

// ns per spring evaluation: wall time / (force evaluations x springs)
double ns_per_spring(double steps_per_s, Index springs, int evals_per_step = 2) {
  return 1e9 / (steps_per_s * evals_per_step * static_cast<double>(springs));
}

// a non-trivial state: every mobile node displaced by up to `amount`, deterministically
Matrix3X displaced(const FaceModel& m, Real amount) {
  Matrix3X x = m.node_rest;
  for (Index n : m.mobile_nodes) x.col(n) += amount * Vec3(std::sin(1.0 + n), std::cos(1.3 * n), std::sin(0.7 * n));
  return x;
}

std::string fmt(double v, int precision = 3) {
  std::ostringstream o;
  o << std::setprecision(precision) << v;
  return o.str();
}
std::string fixed(double v, int decimals) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(decimals) << v;
  return o.str();
}

// physface RK2 from x0 at `threads` threads: steps/s, and the state after `check_steps` steps
struct PhysfaceRun {
  double steps_per_s = 0;
  SimState after;
};
PhysfaceRun run_physface(const FaceModel& m, SimOptions opt, const Matrix3X& x0, int threads, double min_seconds,
                         int check_steps) {
  opt.integrator = Integrator::rk2_midpoint;
  opt.threads = threads;
  PhysfaceRun out;
  {
    SimState s = make_rest_state(m);
    s.x = x0;
    SimScratch scr = make_scratch(m);
    for (int k = 0; k < check_steps; ++k) step(m, opt, s, scr);
    out.after = s;
  }
  SimState s = make_rest_state(m);
  s.x = x0;
  SimScratch scr = make_scratch(m);
  out.steps_per_s = rate([&] { step(m, opt, s, scr); }, min_seconds);
  return out;
}

// one-thread runs pinned to each CPU in turn (at most two), leaving out `skip`; where no CPU can be
// listed, one unpinned run (cpu -1) if `unpinned_fallback`
struct CpuRun {
  int cpu;
  PhysfaceRun run;
};
std::vector<CpuRun> one_thread_on_each_cpu(const FaceModel& m, const SimOptions& sim, const Matrix3X& x0,
                                           double min_seconds, int check_steps, int skip = -1,
                                           bool unpinned_fallback = true) {
  std::vector<int> cpus = OneCpu::available(2);
  if (cpus.empty() && unpinned_fallback) cpus.push_back(-1);
  std::vector<CpuRun> runs;
  for (int cpu : cpus) {
    if (cpu == skip) continue;
    OneCpu pin(cpu);
    runs.push_back({cpu, run_physface(m, sim, x0, 1, min_seconds, check_steps)});
  }
  return runs;
}

// the machine's load and the OpenMP wait policy, stated beside every table (the machine is shared)
std::string conditions(bool pinned_to_one_cpu = true) {
  double load[3] = {0, 0, 0};
  getloadavg(load, 3);
  const char* policy = std::getenv("OMP_WAIT_POLICY");
  std::ostringstream o;
  o << "Load average at the start: " << fixed(load[0], 2) << ", " << fixed(load[1], 2) << ", " << fixed(load[2], 2)
    << " on " << std::thread::hardware_concurrency() << " hardware threads; OMP_WAIT_POLICY "
    << (policy ? policy : "unset (libgomp default: spin, then sleep)") << "; best of 3 runs per figure";
  if (pinned_to_one_cpu)
    o << "; one-thread rates pinned to CPU " << OneCpu::cpu() << " (both sides of every one-thread ratio on the same CPU)";
  o << ".";
  return o.str();
}

bool bit_identical(const SimState& a, const SimState& b) {
  return a.x.size() == b.x.size() && std::memcmp(a.x.data(), b.x.data(), sizeof(Real) * a.x.size()) == 0 &&
         std::memcmp(a.v.data(), b.v.data(), sizeof(Real) * a.v.size()) == 0;
}

}  // namespace

std::string run_scaling(const SpeedOptions& opt) {
  std::ostringstream csv;
  csv << "refine,nodes,springs,volume_elements,drives,threads,cpu,rk2_steps_per_s,ns_per_spring,speedup,bit_identical\n";
  std::ostringstream md;
  md << "## Scaling (default face refined by midpoint subdivision; RK2 midpoint, dt = 0.02 / 4^refine (the refined "
        "faces' step, docs/model.md), volume terms and muscle drives on)\n\n"
     << conditions(false) << "\n\n"
     << "One thread runs on each CPU in turn (pinned): this VM's vCPUs differ in speed from minute to minute, so "
        "the two-thread speed-up is against the faster of them at that moment (the conservative figure), and the "
        "linear-cost ratio uses the faster too.\n\n"
     << "| refine | nodes | springs | volume elements | threads | RK2 steps/s | ns per spring evaluation | "
        "speed-up | 1 vs 2 threads |\n|---:|---:|---:|---:|---:|---:|---:|---:|---|\n";
  const double min_seconds = opt.quick ? 0.1 : 1.0;
  const int check_steps = opt.quick ? 3 : 10;
  double ns_min = 1e30, ns_max = 0;
  // two threads against the sum of both CPUs' one-thread rates: the most any split of the work
  // could reach on this host, whose vCPUs differ in speed (an upper bound: the runs alone share no cache)
  std::ostringstream sums;
  // the plot's series (springs, steps/s, ns per spring): one thread on each CPU measured (at most
  // two, see one_thread_on_each_cpu), then two threads; titled by the CPUs actually used
  std::ostringstream plotted[3];
  std::string titles[3] = {"", "", "2 threads"};
  for (int r = 0; r <= opt.max_refine; ++r) {
    World w;
    if (Status s = load_world("face", {"scene.refine=" + std::to_string(r)}, &w); !s) throw UsageError{s.message};
    const FaceModel& m = w.model;
    const Matrix3X x0 = displaced(m, 0.01);
    // one thread on each CPU, then two threads
    const std::vector<CpuRun> ones = one_thread_on_each_cpu(m, w.scene.sim, x0, min_seconds, check_steps);
    std::size_t fastest = 0;
    for (std::size_t c = 1; c < ones.size(); ++c)
      if (ones[c].run.steps_per_s > ones[fastest].run.steps_per_s) fastest = c;
    const PhysfaceRun& one = ones[fastest].run;
    const PhysfaceRun two = run_physface(m, w.scene.sim, x0, 2, min_seconds, check_steps);
    bool same = true;
    for (const CpuRun& o : ones) same = same && bit_identical(o.run.after, two.after);
    const bool parallel = !m.force_layout.parts.empty();
    const double ns_one = ns_per_spring(one.steps_per_s, m.n_springs);
    ns_min = std::min(ns_min, ns_one), ns_max = std::max(ns_max, ns_one);
    for (std::size_t k = 0; k <= ones.size(); ++k) {
      const bool is_two = k == ones.size();
      const PhysfaceRun& run = is_two ? two : ones[k].run;
      const int threads = is_two ? 2 : 1, cpu = is_two ? -1 : ones[k].cpu;
      const double ns = ns_per_spring(run.steps_per_s, m.n_springs);
      const double speedup = run.steps_per_s / one.steps_per_s;
      csv << r << "," << m.n_nodes << "," << m.n_springs << "," << m.volumes.size() << "," << m.drives.size() << ","
          << threads << "," << cpu << "," << run.steps_per_s << "," << ns << "," << speedup << "," << (same ? 1 : 0)
          << "\n";
      const std::size_t series = is_two ? 2 : k;
      plotted[series] << m.n_springs << " " << run.steps_per_s << " " << ns << "\n";
      if (!is_two) titles[series] = cpu >= 0 ? "1 thread, CPU " + std::to_string(cpu) : std::string("1 thread (unpinned)");
      md << "| " << r << " | " << m.n_nodes << " | " << m.n_springs << " | " << m.volumes.size() << " | " << threads
         << (is_two ? std::string(parallel ? "" : " (below threshold: 1 used)")
                    : " (" + (cpu >= 0 ? "CPU " + std::to_string(cpu) : std::string("unpinned")) +
                          (ones.size() > 1 && k == fastest ? ", faster)" : ")"))
         << " | " << fixed(run.steps_per_s, 0) << " | " << fixed(ns, 2) << " | " << fixed(speedup, 2) << "x | "
         << (is_two ? (same ? "bit-identical" : "DIFFERENT") : "") << " |\n";
    }
    if (parallel && ones.size() > 1) {
      double sum = 0;
      for (const CpuRun& o : ones) sum += o.run.steps_per_s;
      sums << "- refine " << r << " (" << m.n_springs << " springs): two threads " << fixed(two.steps_per_s / one.steps_per_s, 2)
           << "x the faster CPU's one thread, " << fixed(two.steps_per_s / sum, 2)
           << " of the two CPUs' one-thread rates summed (" << fixed(sum, 0) << " steps/s)\n";
    }
    std::cout << "scaling: refine " << r << ", " << m.n_springs << " springs: " << fixed(one.steps_per_s, 0) << " / "
              << fixed(two.steps_per_s, 0) << " RK2 steps/s on 1 (the faster CPU) / 2 threads\n"
              << std::flush;
  }
  md << "\nns per spring evaluation on one thread, largest / smallest over the sizes: " << fixed(ns_max / ns_min, 2)
     << " (1.00 = perfectly linear cost). Models with at least " << ForceLayout::kParallelMinSprings
     << " springs use the two-part parallel layout (on one thread too).\n\n";
  if (!sums.str().empty())
    md << "Two threads against the sum of the two CPUs' one-thread rates (the most a split of the work could reach "
          "with both vCPUs at their speeds alone; an upper bound, since alone a thread has the caches to itself):\n\n"
       << sums.str() << "\n";
  const fs::path dir(opt.out_dir);
  write_text_file_or_throw((dir / "scaling.csv").string(), csv.str());
  // plotted: steps/s and ns per spring evaluation against the model size, per CPU and thread count
  if (have_gnuplot()) {
    std::ostringstream gp;
    for (int k = 0; k < 3; ++k) gp << "$s" << k << " << EOD\n" << plotted[k].str() << "EOD\n";
    gp << "set terminal pngcairo size 1100,460 font ',10'\nset output "
       << gp_quoted("scaling.png") << "\nset logscale x\nset xlabel 'springs'\nset key font ',8'\n"
       << "set format x '10^{%L}'\nset multiplot layout 1,2\n";
    const std::pair<int, const char*> panels[] = {{2, "RK2 steps/s"}, {3, "ns per spring evaluation"}};
    for (const auto& [column, label] : panels) {
      gp << (column == 2 ? "set logscale y\nset format y '10^{%L}'\nset key top right\n"
                         : "unset logscale y\nset format y '%g'\nset yrange [0:*]\nset key bottom right\n")
         << "set ylabel '" << label << "'\nset title '" << label << " (default face refined 0.." << opt.max_refine << "x)'\nplot ";
      bool first = true;
      for (int k = 0; k < 3; ++k) {
        if (plotted[k].str().empty()) continue;
        gp << (first ? "" : ", ") << "$s" << k << " using 1:" << column << " with linespoints lt " << k + 1 << " title '"
           << titles[k] << "'";
        first = false;
      }
      gp << "\n";
    }
    gp << "unset multiplot\n";
    if (plot_with_gnuplot(dir, "scaling.gp", gp.str())) md << "![scaling](scaling.png)\n\n";
  }
  write_text_file_or_throw((dir / "scaling.md").string(), md.str());
  return md.str();
}

std::string run_peers(const SpeedOptions& opt) {
  std::ostringstream csv;
  csv << "lattice,nodes,springs,method,steps_per_s,ns_per_spring,physface_1t_over_this\n";
  std::ostringstream pcsv;
  pcsv << "lattice,springs,precision,steps_per_s,max_deviation_from_double_rel,steps\n";
  std::ostringstream md, pmd;
  md << "## Peers (box lattice of hexahedra with face cross-struts, bottom layer fixed, no gravity, every mobile "
        "node displaced by 0.01 at t = 0; dt = 0.02)\n\n"
     << "Bullet: " << bullet_description() << ". " << conditions() << "\n\n"
     << "| lattice | nodes | springs | method | steps/s | ns per spring evaluation | physface (1 thread) vs this |\n"
     << "|---|---:|---:|---|---:|---:|---:|\n";
  pmd << "## float vs double (the same templated SoA RK2 solver, springs and damping, compiled for each)\n\n"
      << "| lattice | springs | precision | steps/s | float / double speed | max deviation from double after N steps "
         "(relative to size) |\n|---|---:|---:|---:|---:|---|\n";
  struct Size { const char* name; int nx, ny, nz; };
  const Size sizes[] = {{"12x8x9", 12, 8, 9}, {"30x16x25", 30, 16, 25}};
  const double min_seconds = opt.quick ? 0.1 : 1.0;
  for (const Size& z : sizes) {
    World w;
    const std::vector<std::string> o = {"box.nx=" + std::to_string(z.nx), "box.ny=" + std::to_string(z.ny),
                                        "box.nz=" + std::to_string(z.nz), "box.fixed=bottom", "box.cross_struts=true",
                                        "lattice.gravity=[0.0, 0.0, 0.0]"};
    if (Status s = load_world("lattice", o, &w); !s) throw UsageError{s.message};
    const FaceModel& m = w.model;
    const double dt = w.scene.sim.dt;
    const Matrix3X x0 = displaced(m, 0.01 * w.scene.box.spacing);
    struct Row { std::string method; double rate; };
    std::vector<Row> rows;
    const int check = 50;
    // the one-thread rates on one CPU (see OneCpu), the two-thread run on both
    std::unique_ptr<OneCpu> pin = std::make_unique<OneCpu>();
    const PhysfaceRun one = run_physface(m, w.scene.sim, x0, 1, min_seconds, check);
    rows.push_back({"physface rk2, 1 thread", one.steps_per_s});
    {
      // the same without offset runs: the generic kernels an irregular mesh's springs use (the
      // box lattice's rows are runs of i -> i + d; this row shows what that structure is worth)
      FaceModel generic = m;
      build_force_layout(generic, false);
      const PhysfaceRun g = run_physface(generic, w.scene.sim, x0, 1, min_seconds, check);
      rows.push_back({"physface rk2, 1 thread, offset runs off (generic kernels)", g.steps_per_s});
    }
    // the plain reference computes the same physics: check it, then time it
    double ref_dev = 0;
    {
      ReferenceRk2 ref(m, x0);
      for (int k = 0; k < check; ++k) ref.step(dt);
      ref_dev = (ref.positions() - one.after.x).cwiseAbs().maxCoeff() / m.size();
    }
    {
      ReferenceRk2 ref(m, x0);
      rows.push_back({"plain reference rk2 (AoS, scalar, double)", rate([&] { ref.step(dt); }, min_seconds)});
      if (!std::isfinite(ref.checksum())) rows.back().method += " (non-finite state!)";
    }
    if (bullet_available()) {
      BulletSoftBodyBaseline bullet(m, x0);
      rows.push_back({"Bullet btSoftBody, 1 solver iteration", rate([&] { bullet.step(dt); }, min_seconds)});
      if (!std::isfinite(bullet.checksum())) rows.back().method += " (non-finite state!)";
    } else {
      std::cout << "peers: " << bullet_description() << "\n";
    }
    pin.reset();
    // one thread on the other CPU too: the two-thread speed-up is stated against the faster one
    // (the vCPUs' speeds differ from minute to minute; the peers' ratios stay on the pinned CPU)
    double fastest_one = one.steps_per_s, sum_ones = one.steps_per_s;
    std::vector<Row> others;
    for (const CpuRun& o : one_thread_on_each_cpu(m, w.scene.sim, x0, min_seconds, check, OneCpu::cpu(), false)) {
      fastest_one = std::max(fastest_one, o.run.steps_per_s);
      sum_ones += o.run.steps_per_s;
      others.push_back({"physface rk2, 1 thread on CPU " + std::to_string(o.cpu) + " (the other CPU)", o.run.steps_per_s});
    }
    const PhysfaceRun two = run_physface(m, w.scene.sim, x0, 2, min_seconds, check);
    rows.insert(rows.begin() + 1, others.begin(), others.end());
    rows.insert(rows.begin() + 1 + static_cast<std::ptrdiff_t>(others.size()),
                {std::string("physface rk2, 2 threads") + (m.force_layout.parts.empty() ? " (below threshold: 1 used)" : "") +
                     (bit_identical(one.after, two.after) ? "" : " DIFFERENT RESULT") + ": " +
                     fixed(two.steps_per_s / fastest_one, 2) + "x the faster CPU's one thread" +
                     (others.empty() || m.force_layout.parts.empty()
                          ? std::string()
                          : ", " + fixed(two.steps_per_s / sum_ones, 2) + " of both CPUs' one-thread rates summed"),
                 two.steps_per_s});
    for (const Row& r : rows) {
      const double ns = ns_per_spring(r.rate, m.n_springs);
      csv << z.name << "," << m.n_nodes << "," << m.n_springs << ",\"" << r.method << "\"," << r.rate << "," << ns << ","
          << one.steps_per_s / r.rate << "\n";
      md << "| " << z.name << " | " << m.n_nodes << " | " << m.n_springs << " | " << r.method << " | " << fixed(r.rate, 0)
         << " | " << fixed(ns, 2) << " | " << fixed(one.steps_per_s / r.rate, 2) << "x |\n";
    }
    md << "| " << z.name << " | | | (physface vs plain reference after " << check << " steps: max deviation "
       << fmt(ref_dev, 2) << " of the size) | | | |\n";
    std::cout << "peers: " << z.name << " (" << m.n_springs << " springs): physface " << fixed(one.steps_per_s, 0)
              << " steps/s\n"
              << std::flush;
    // float vs double on the same lattice
    const int n_check = 500;
    Matrix3X x_double;
    double rate_double = 0;
    OneCpu pin_precision;
    for (bool single : {false, true}) {
      auto solver = make_precision_rk2(m, x0, single);
      for (int k = 0; k < n_check; ++k) solver->step(dt);
      const Matrix3X x = solver->positions();
      if (!single) x_double = x;
      const double dev = (x - x_double).cwiseAbs().maxCoeff() / m.size();
      auto timed = make_precision_rk2(m, x0, single);
      const double r = rate([&] { timed->step(dt); }, min_seconds);
      if (!single) rate_double = r;
      pcsv << z.name << "," << m.n_springs << "," << timed->precision() << "," << r << "," << dev << "," << n_check << "\n";
      pmd << "| " << z.name << " | " << m.n_springs << " | " << timed->precision() << " | " << fixed(r, 0) << " | "
          << fixed(r / rate_double, 2) << "x | " << (single ? fmt(dev, 2) + " (N = " + std::to_string(n_check) + ")" : "0 (reference)")
          << " |\n";
    }
  }
  {
    World face;
    if (Status s = load_world("face", {}, &face); !s) throw UsageError{s.message};
    pmd << "\nRounding the default face's rest lattice to float gives a spurious strain of up to "
        << fmt(float_rest_strain_noise(face.model), 2)
        << " (|(|r| - l)| / l at rest); double keeps it near 1e-16, which the force tests rely on (1e-12).\n\n";
  }
  md << "\n";
  const fs::path dir(opt.out_dir);
  write_text_file_or_throw((dir / "peers.csv").string(), csv.str());
  write_text_file_or_throw((dir / "precision.csv").string(), pcsv.str());
  write_text_file_or_throw((dir / "peers.md").string(), md.str() + pmd.str());
  return md.str() + pmd.str();
}

}  // namespace physface
