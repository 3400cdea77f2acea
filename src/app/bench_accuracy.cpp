// Work-precision and stability suites. Everything is measured in the same run: the reference
// solutions (RK4 at a dt 16x below the smallest swept one, and a tightly converged equilibrium)
// and every integrator's error and wall time.
#include "app/bench_accuracy.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "app/gnuplot.h"
#include "app/output_files.h"

namespace physface {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

const std::vector<Integrator> kIntegrators = {Integrator::explicit_euler, Integrator::euler, Integrator::symplectic_euler,
                                              Integrator::rk2_midpoint,   Integrator::rk2_heun, Integrator::rk4,
                                              Integrator::implicit_euler};

// the scenario of a scene: what is switched on at t = 0
ControlRequest scenario(const World& w) {
  ControlRequest r;
  if (w.scene.kind == SceneKind::patch && w.rig.find("patch_muscle") >= 0) r.muscles.push_back({"patch_muscle", 0.8});
  if (w.scene.kind == SceneKind::face && w.facs.find_expression("happiness")) r.expressions.push_back({"happiness", 1.0});
  return r;
}

SimState start_state(const World& w, const Controls& c) {
  SimState s = make_rest_state(w.model);
  apply_controls(w.model, w.rig, c, s);
  return s;
}

// the scene's options with another integrator and dt (LDLT for implicit Euler: exact solves)
SimOptions options_for(const World& w, Integrator integ, Real dt) {
  SimOptions opt = w.scene.sim;
  opt.integrator = integ;
  opt.dt = dt;
  opt.linear_solver = LinearSolver::ldlt;
  return opt;
}

// integrates to time T, keeping the positions at T/n, 2T/n, ..., T (the wall time excludes the
// copies); false if the watchdog stopped it
bool trajectory_points(const World& w, const Controls& c, Integrator integ, Real dt, Real T, int n,
                       std::vector<Matrix3X>* points, double* wall) {
  const SimOptions opt = options_for(w, integ, dt);
  SimState s = start_state(w, c);
  SimScratch scr = make_scratch(w.model);
  WatchdogReport r;
  points->clear();
  *wall = 0;
  for (int k = 0; k < n; ++k) {
    const auto t0 = Clock::now();
    const bool ok = run_for(w.model, opt, w.scene.watchdog, T / n, s, scr, &r);
    *wall += seconds_since(t0);
    if (!ok) return false;
    points->push_back(s.x);
  }
  return true;
}

// true if a run to T stays stable (the watchdog never fires)
bool stays_stable(const World& w, const Controls& c, Integrator integ, Real dt, Real T) {
  std::vector<Matrix3X> end;
  double wall;
  return trajectory_points(w, c, integ, dt, T, 1, &end, &wall);
}

// largest dt in [lo, hi] for which a run to T stays stable (bisection in log dt)
Real largest_stable_dt(const World& w, const Controls& c, Integrator integ, Real T, Real lo, Real hi, int iterations) {
  if (stays_stable(w, c, integ, hi, T)) return hi;
  if (!stays_stable(w, c, integ, lo, T)) return 0;
  for (int k = 0; k < iterations; ++k) {
    const Real mid = std::sqrt(lo * hi);
    if (stays_stable(w, c, integ, mid, T)) lo = mid;
    else hi = mid;
  }
  return lo;
}

std::string fmt(double v, int precision = 3) {
  std::ostringstream o;
  o << std::setprecision(precision) << v;
  return o.str();
}

}  // namespace

std::string run_work_precision(const AccuracyOptions& opt) {
  std::ostringstream csv;
  csv << "scene,integrator,dt,traj_max_rel,traj_rms_rel,wall_to_T_s,eq_max_rel,wall_to_eq_s,eq_steps\n";
  std::ostringstream md;
  md << "## Work-precision\n\n";
  const int n_dt = opt.quick ? 3 : 5;
  constexpr int kCheckpoints = 4;  // trajectory errors at T/4, T/2, 3T/4 and T
  for (const auto& scene : opt.scenes) {
    World w;
    if (Status s = load_world(scene, {}, &w); !s) throw UsageError{s.message};
    Controls c;
    if (Status s = resolve_controls(w.rig, w.facs, scenario(w), &c); !s) throw UsageError{s.message};
    // every dt is cap / 2^k, so each run lands exactly on T; each integrator's sweep starts at its
    // largest stable dt of that ladder (measured, not assumed)
    const Real cap = 4 * w.scene.sim.dt;
    const Real T = cap * (opt.quick ? 8 : 32), size = w.model.size();
    std::vector<Real> dt_max;
    Real dt_min = cap;
    for (Integrator integ : kIntegrators) {
      Real d = 0;
      for (int k = 0; k < 8 && d == 0; ++k) {
        if (integ == Integrator::implicit_euler || stays_stable(w, c, integ, cap / std::pow(2.0, k), T))
          d = cap / std::pow(2.0, k);
      }
      dt_max.push_back(d);
      if (d > 0) dt_min = std::min(dt_min, d / std::pow(2.0, n_dt - 1));
    }
    // references: RK4 at dt_min / 16 to T (positions at the checkpoints), and a tightly
    // converged equilibrium
    std::vector<Matrix3X> ref;
    double wall;
    trajectory_points(w, c, Integrator::rk4, dt_min / 16, T, kCheckpoints, &ref, &wall);
    SimState eq_ref = start_state(w, c);
    {
      SimScratch scr = make_scratch(w.model);
      EquilibriumOptions tight = w.scene.equilibrium;
      tight.tol_force = 1e-9;
      tight.tol_speed = 1e-8;
      tight.max_time = opt.quick ? 200 : 1e4;
      run_to_equilibrium(w.model, w.scene.sim, tight, w.scene.watchdog, eq_ref, scr);
    }
    md << "### " << scene << " (T = " << T << "; trajectory errors: the largest at t = T/4, T/2, 3T/4 and T; "
       << "relative to the model size " << fmt(size) << ")\n\n"
       << "| integrator | dt | trajectory error (max) | wall to T (s) | equilibrium error (max) | wall to equilibrium (s) | order (measured / theory) |\n"
       << "|---|---:|---:|---:|---:|---:|---|\n";
    for (std::size_t i = 0; i < kIntegrators.size(); ++i) {
      const Integrator integ = kIntegrators[i];
      if (dt_max[i] <= 0) continue;
      std::vector<double> dts, errs;
      for (int k = 0; k < n_dt; ++k) {
        const Real dt = dt_max[i] / std::pow(2.0, k);
        std::vector<Matrix3X> points;
        double wall_T = 0;
        const bool ok = trajectory_points(w, c, integ, dt, T, kCheckpoints, &points, &wall_T);
        double traj_max = NAN, traj_rms = NAN;
        if (ok) {
          // the largest error over the checkpoints (the transient's early part included)
          traj_max = traj_rms = 0;
          for (int p = 0; p < kCheckpoints; ++p) {
            const Matrix3X d = points[p] - ref[p];
            traj_max = std::max(traj_max, d.colwise().norm().maxCoeff() / size);
            traj_rms = std::max(traj_rms, std::sqrt(d.squaredNorm() / d.cols()) / size);
          }
          dts.push_back(dt);
          errs.push_back(traj_max);
        }
        // time to equilibrium within the scene's tolerance, and the distance from the reference
        const SimOptions so = options_for(w, integ, dt);
        SimState e = start_state(w, c);
        SimScratch scr = make_scratch(w.model);
        const auto t0 = Clock::now();
        EquilibriumSummary sum;
        // --quick (a smoke test): implicit Euler's equilibrium (a CG or LDLT solve per step, 50-100x
        // dearer) is skipped
        const bool skip_eq = opt.quick && integ == Integrator::implicit_euler;
        if (skip_eq) sum.termination = Termination::max_time;
        else sum = run_to_equilibrium(w.model, so, w.scene.equilibrium, w.scene.watchdog, e, scr);
        const double wall_eq = seconds_since(t0);
        const double eq_err = sum.usable() ? (e.x - eq_ref.x).colwise().norm().maxCoeff() / size : NAN;
        csv << scene << "," << integrator_name(integ) << "," << dt << "," << traj_max << "," << traj_rms << "," << wall_T << ","
            << eq_err << "," << wall_eq << "," << sum.steps << "\n";
        std::string order;
        if (k == n_dt - 1 && errs.size() >= 2) {
          const double p = std::log(errs[errs.size() - 2] / errs.back()) / std::log(dts[dts.size() - 2] / dts.back());
          const int theory = integ == Integrator::rk4 ? 4 : (integ == Integrator::rk2_midpoint || integ == Integrator::rk2_heun) ? 2 : 1;
          order = fmt(p, 2) + " / " + std::to_string(theory);
        }
        md << "| " << integrator_name(integ) << " | " << fmt(dt) << " | " << (ok ? fmt(traj_max) : "diverged") << " | "
           << fmt(wall_T) << " | " << (sum.usable() ? fmt(eq_err) : skip_eq ? "skipped (--quick)" : "-") << " | "
           << (skip_eq ? "-" : fmt(wall_eq)) << " | " << order << " |\n";
      }
    }
    md << "\n";
  }
  const fs::path dir(opt.out_dir);
  write_text_file_or_throw((dir / "work_precision.csv").string(), csv.str());
  if (have_gnuplot()) {
    std::ostringstream gp;
    const std::string csv_file = gp_quoted("work_precision.csv");
    gp << "set datafile separator ','\nset terminal pngcairo size 1500,560 font ',10'\nset output " << gp_quoted("work_precision.png")
       << "\nset logscale xy\nset xlabel 'wall time to T (s)'\nset ylabel 'trajectory error / model size'\nset key top right font ',8'\nset format x '10^{%L}'\nset format y '10^{%L}'\n"
       << "set multiplot layout 1," << opt.scenes.size() << "\n";
    // each point labelled with its dt, in its curve's colour
    for (const auto& scene : opt.scenes) {
      gp << "set title '" << scene << "'\nplot ";
      for (std::size_t i = 0; i < kIntegrators.size(); ++i) {
        std::ostringstream xs;
        xs << "(strcol(1) eq '" << scene << "' && strcol(2) eq '" << integrator_name(kIntegrators[i]) << "' ? $6 : 1/0)";
        const std::string x = xs.str();
        gp << (i ? ", " : "") << csv_file << " using " << x << ":4 with linespoints lt " << i + 1 << " title '"
           << integrator_name(kIntegrators[i]) << "', " << csv_file << " using " << x
           << ":4:(sprintf('%g', $3)) with labels font ',7' offset char 0.4,0.6 left tc lt " << i + 1 << " notitle";
      }
      gp << "\n";
    }
    gp << "unset multiplot\n";
    if (plot_with_gnuplot(dir, "work_precision.gp", gp.str()))
      md << "![work-precision](work_precision.png)\n\nEach point is labelled with its dt.\n\n";
  }
  write_text_file_or_throw((dir / "work_precision.md").string(), md.str());
  return md.str();
}

std::string run_stability_map(const AccuracyOptions& opt) {
  std::ostringstream csv;
  csv << "integrator,beta_over_alpha,volume,largest_stable_dt\n";
  std::ostringstream md;
  md << "## Stability map (patch scene, largest stable dt by bisection; watchdog = divergence)\n\n";
  const std::vector<double> ratios = opt.quick ? std::vector<double>{1, 100, 1e4} : std::vector<double>{1, 10, 100, 1e3, 1e4};
  const std::vector<double> volumes = opt.quick ? std::vector<double>{0, 10} : std::vector<double>{0, 1, 10, 100};
  constexpr Real kLargestTried = 0.5;  // the bisection's upper end: "stable at every dt tried"
  Real scene_dt = 0;
  md << "| integrator | volume k_v |";
  for (double r : ratios) md << " beta/alpha = " << fmt(r) << " |";
  md << "\n|---|---:|";
  for (std::size_t i = 0; i < ratios.size(); ++i) md << "---:|";
  md << "\n";
  for (Integrator integ : kIntegrators) {
    for (double vol : volumes) {
      md << "| " << integrator_name(integ) << " | " << vol << " |";
      for (double r : ratios) {
        std::vector<std::string> o;
        // stretched start: the knee at 5% strain so beta is active
        for (const char* layer : {"epidermis", "dermis", "subcutaneous", "muscle"}) {
          o.push_back(std::string("lattice.") + layer + ".beta=" + fmt(r * (std::string(layer) == "subcutaneous" ? 0.15 : 0.49), 6));
          o.push_back(std::string("lattice.") + layer + ".alpha=" + fmt(std::string(layer) == "subcutaneous" ? 0.15 : 0.49, 6));
          o.push_back(std::string("lattice.") + layer + ".strain_knee=0.05");
        }
        o.push_back("lattice.dermis.volume=" + fmt(vol));
        o.push_back("lattice.subcutaneous.volume=" + fmt(vol));
        World w;
        if (Status s = load_world("patch", o, &w); !s) throw UsageError{s.message};
        Controls c;
        resolve_controls(w.rig, w.facs, scenario(w), &c);
        scene_dt = w.scene.sim.dt;
        const Real dt = largest_stable_dt(w, c, integ, opt.quick ? 0.5 : 4.0, opt.quick ? 2e-4 : 1e-5, kLargestTried,
                                          opt.quick ? 5 : 10);
        csv << integrator_name(integ) << "," << r << "," << vol << "," << dt << "\n";
        if (dt >= kLargestTried) md << " >= " << fmt(kLargestTried) << " |";
        else md << " " << fmt(dt) << " |";
      }
      md << "\n";
    }
  }
  const fs::path dir(opt.out_dir);
  write_text_file_or_throw((dir / "stability.csv").string(), csv.str());
  // the map plotted: largest stable dt against beta/alpha, one curve per integrator, one panel per
  // volume weight (a point on the top line is a lower bound: stable at every dt tried)
  if (have_gnuplot()) {
    const std::string csv_file = gp_quoted("stability.csv");
    std::ostringstream gp;
    gp << "set datafile separator ','\nset terminal pngcairo size " << 380 * volumes.size() + 120 << ",520 font ',10'\n"
       << "set output " << gp_quoted("stability.png") << "\nset logscale xy\nset xlabel 'beta / alpha'\n"
       << "set ylabel 'largest stable dt'\nset key bottom left font ',8'\nset format x '10^{%L}'\nset yrange [*:" << 2 * kLargestTried
       << "]\nset multiplot layout 1," << volumes.size() << "\n";
    for (double vol : volumes) {
      gp << "set title 'volume weight k_v = " << fmt(vol) << "'\nplot " << kLargestTried << " with lines dt 3 lc 'grey' title 'largest dt tried', "
         << scene_dt << " with lines dt 2 lc 'black' title 'scene dt (" << fmt(scene_dt) << ")'";
      for (std::size_t i = 0; i < kIntegrators.size(); ++i)
        gp << ", " << csv_file << " using (strcol(1) eq '" << integrator_name(kIntegrators[i]) << "' && $3 == " << vol
           << " ? $2 : 1/0):4 with linespoints lt " << i + 1 << " title '" << integrator_name(kIntegrators[i]) << "'";
      gp << "\n";
    }
    gp << "unset multiplot\n";
    if (plot_with_gnuplot(dir, "stability.gp", gp.str()))
      md << "\n![stability map](stability.png)\n\nA point on the top line (dt " << fmt(kLargestTried)
         << ") is a lower bound: stable at every dt tried.\n";
  }
  // refined faces: their stiffer skin and volume terms (docs/model.md, "Refined faces") lower the
  // explicit limit; they step at sim.dt / 4^refine, and this table shows the margin that leaves
  std::ostringstream rcsv;
  rcsv << "refine,springs,largest_stable_dt_rk2,dt_used,margin\n";
  const Real T = opt.quick ? 1.0 : 5.0;
  md << "\n## Explicit limit of the refined faces (face, happiness switched on at t = 0, RK2 midpoint to t = " << fmt(T)
     << ", bisection)\n\n| refine | springs | largest stable dt | dt used (sim.dt / 4^refine) | margin |\n"
        "|---:|---:|---:|---:|---:|\n";
  for (int level = 0; level <= (opt.quick ? 1 : 2); ++level) {
    World w;
    if (Status s = load_world("face", {"scene.refine=" + std::to_string(level)}, &w); !s) throw UsageError{s.message};
    Controls c;
    resolve_controls(w.rig, w.facs, scenario(w), &c);
    const Real used = w.scene.sim.dt;
    const Real limit = largest_stable_dt(w, c, Integrator::rk2_midpoint, T, used / 4, 8 * used, opt.quick ? 5 : 10);
    rcsv << level << "," << w.model.n_springs << "," << limit << "," << used << "," << limit / used << "\n";
    md << "| " << level << " | " << w.model.n_springs << " | " << fmt(limit) << " | " << fmt(used) << " | "
       << fmt(limit / used) << "x |\n";
  }
  write_text_file_or_throw((dir / "stability_refined.csv").string(), rcsv.str());
  write_text_file_or_throw((dir / "stability.md").string(), md.str());
  return md.str();
}

}  // namespace physface
