#pragma once
// Time to an equilibrium, static against dynamic, for `physface bench --suite equilibrium`.
#include <string>

namespace physface {

struct EquilibriumBenchOptions {
  bool quick = false;    // happiness on the default face only
  std::string out_dir;   // equilibrium.csv, equilibrium.md, equilibrium.png (with gnuplot)
};

/// Settles the six expressions on the default face (and the refine-1 face unless quick) from rest with
/// the static solve, Newton (refine 0) and the dynamic relaxation, timed in the same run; the dynamic
/// settle is the baseline of the ratios. Returns the markdown.
std::string run_equilibrium_bench(const EquilibriumBenchOptions& options);

}  // namespace physface
