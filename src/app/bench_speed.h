#pragma once
// Speed suites of `physface bench`: scaling with refinement on 1 and 2 threads, and the peers
// (plain reference RK2, Bullet btSoftBody, float vs double) on identical box lattices.
#include <string>

namespace physface {

struct SpeedOptions {
  bool quick = false;
  std::string out_dir;  // CSV and markdown go here
  int max_refine = 3;   // scaling: face refined 0..max_refine times
};

/// The default face refined 0..max_refine times (midpoint subdivision): RK2 steps/s and ns per
/// spring evaluation on 1 and 2 threads, 1-vs-2-thread bit-identity; writes scaling.csv/.md.
std::string run_scaling(const SpeedOptions& options);

/// Box lattices (hexahedra with face cross-struts, bottom layer fixed) of ~6,500 and ~100,000
/// springs: physface RK2 (1 and 2 threads), the plain reference RK2, Bullet btSoftBody (when
/// built), and the float/double solver; writes peers.csv/.md and precision.csv.
std::string run_peers(const SpeedOptions& options);

}  // namespace physface
