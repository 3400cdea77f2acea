#pragma once
// Extreme cases of `physface bench --suite extreme`: each run to equilibrium or to a clean watchdog
// stop with explicit RK2 and implicit Euler, outcome tabulated.
#include <string>

namespace physface {

struct ExtremeOptions {
  bool quick = false;
  std::string out_dir;  // extreme.csv and extreme.md go here
};

/// Every muscle at full contraction with the jaw fully open (face); beta/alpha = 10^4; dt at 2x
/// the measured explicit limit; a nearly flat element; masses spanning 10^4 (patch). Returns the
/// markdown table.
std::string run_extreme_cases(const ExtremeOptions& options);

}  // namespace physface
