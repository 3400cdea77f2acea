// The static solvers against the paper's dynamic relaxation: wall time from rest to the equilibrium
// of each expression, iterations or steps, the residual reached, the potential energy, and how far
// apart the solutions are. Ratios are against the dynamic settle measured in the same run.
#include "app/bench_equilibrium.h"

#include <filesystem>
#include <iomanip>
#include <sstream>
#include <vector>

#include "app/gnuplot.h"
#include "app/output_files.h"
#include "physface/app/session.h"
#include "physface/sim/forces.h"

namespace physface {

namespace fs = std::filesystem;

namespace {

struct Run {
  std::string solver;
  double seconds = 0;
  long long work = 0;  // RK2 steps or solver iterations
  Real residual = 0;
  Real energy = 0;
  Matrix3X surface;
};

Run settle_once(const World& base, EquilibriumSolver solver, const std::string& expression) {
  World w = base;  // the solver is the scene's equilibrium.solver
  w.scene.equilibrium.solver = solver;
  ControlRequest request;
  request.expressions.push_back({expression, 1.0});
  SettleResult r;
  if (Status s = settle(w, request, &r); !s) throw UsageError{s.message};
  if (!r.summary.usable()) throw UsageError{"bench --suite equilibrium: " + expression + ": " + r.summary.message};
  Run out;
  out.solver = equilibrium_solver_name(solver);
  const bool statics = solver != EquilibriumSolver::dynamic && r.note.empty();
  out.seconds = statics ? r.statics.seconds : r.summary.wall_seconds;
  out.work = statics ? r.statics.iterations : r.summary.steps;
  out.residual = r.summary.final_residual.max_force;
  out.energy = potential_energy(w.model, r.state.x.data(), r.state.drive_target.data());
  out.surface = surface_positions(w.model, r.state);
  return out;
}

std::string num(double v, int precision = 3) {
  std::ostringstream o;
  o << std::setprecision(precision) << v;
  return o.str();
}

}  // namespace

std::string run_equilibrium_bench(const EquilibriumBenchOptions& opt) {
  const std::vector<std::string> expressions =
      opt.quick ? std::vector<std::string>{"happiness"}
                : std::vector<std::string>{"happiness", "sadness", "surprise", "fear", "anger", "disgust"};
  const std::vector<int> refines = opt.quick ? std::vector<int>{0} : std::vector<int>{0, 1};
  std::ostringstream csv, md;
  csv << "refine,nodes,expression,solver,wall_s,work,residual,energy,distance_to_static_cm,speedup_vs_dynamic\n";
  md << "\n## Static equilibrium against the dynamic settle (`bench --suite equilibrium`)\n\n"
     << "From rest to the equilibrium of each expression at emphasis 1; `work` is L-BFGS or Newton iterations,"
     << " or RK2 steps; `speed-up` is the dynamic settle's wall time over the solver's, both in this run.\n\n"
     << "| refine | nodes | expression | solver | wall s | work | residual | energy | from static (cm) | speed-up |\n"
     << "|---:|---:|---|---|---:|---:|---:|---:|---:|---:|\n";
  std::ostringstream plot_data;
  for (int refine : refines) {
    World w;
    if (Status s = load_world("face", {"scene.refine=" + std::to_string(refine)}, &w); !s) throw UsageError{s.message};
    double static_total = 0, dynamic_total = 0;
    for (const std::string& e : expressions) {
      std::vector<Run> runs;
      runs.push_back(settle_once(w, EquilibriumSolver::lbfgs, e));
      if (refine == 0) runs.push_back(settle_once(w, EquilibriumSolver::newton, e));
      runs.push_back(settle_once(w, EquilibriumSolver::dynamic, e));
      const Run& statics = runs.front();
      const Run& dynamic = runs.back();
      static_total += statics.seconds;
      dynamic_total += dynamic.seconds;
      for (const Run& r : runs) {
        const Real apart = (r.surface - statics.surface).colwise().norm().maxCoeff();
        const double speedup = dynamic.seconds / std::max(r.seconds, 1e-9);
        csv << refine << "," << w.model.n_nodes << "," << e << "," << r.solver << "," << r.seconds << "," << r.work << ","
            << r.residual << "," << std::setprecision(12) << r.energy << std::setprecision(6) << "," << apart << "," << speedup << "\n";
        md << "| " << refine << " | " << w.model.n_nodes << " | " << e << " | " << r.solver << " | " << num(r.seconds) << " | "
           << r.work << " | " << num(r.residual, 2) << " | " << num(r.energy, 9) << " | " << num(apart, 2) << " | "
           << num(speedup, 3) << " |\n";
      }
    }
    plot_data << w.model.n_nodes << " " << static_total << " " << dynamic_total << "\n";
  }
  md << "\n";
  write_text_file_or_throw((fs::path(opt.out_dir) / "equilibrium.csv").string(), csv.str());
  write_text_file_or_throw((fs::path(opt.out_dir) / "equilibrium_size.dat").string(), plot_data.str());
  if (have_gnuplot())
    plot_with_gnuplot(opt.out_dir, "equilibrium.gp",
                      "set terminal pngcairo size 800,500\nset output 'equilibrium.png'\nset logscale xy\n"
                      "set xlabel 'lattice nodes'\nset ylabel 'wall s, all expressions'\nset key top left\n"
                      "plot 'equilibrium_size.dat' using 1:2 with linespoints title 'static (L-BFGS + Newton polish)', "
                      "'equilibrium_size.dat' using 1:3 with linespoints title 'dynamic (RK2 relaxation)'\n");
  write_text_file_or_throw((fs::path(opt.out_dir) / "equilibrium.md").string(), md.str());
  return md.str();
}

}  // namespace physface
