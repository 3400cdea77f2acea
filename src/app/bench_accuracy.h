#pragma once
// Error against run time (work-precision) and the stability map, for `physface bench --suite`.
#include <string>
#include <vector>

#include "physface/app/session.h"

namespace physface {

struct AccuracyOptions {
  bool quick = false;
  std::string out_dir;                  // CSV, markdown and plots go here
  std::vector<std::string> scenes{"lattice", "patch", "face"};
};

/// Sweeps dt for every integrator on each scene; writes work_precision.csv/.md (and .png when
/// gnuplot is installed); returns the markdown summary.
std::string run_work_precision(const AccuracyOptions& options);

/// Largest stable dt per integrator against beta/alpha and the volume weight, by bisection on dt
/// with the watchdog as the divergence test; writes stability.csv/.md (and .png); returns markdown.
std::string run_stability_map(const AccuracyOptions& options);

}  // namespace physface
