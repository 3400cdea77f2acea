#pragma once
// Speed suites of `physface bench`: scaling with refinement on 1 and 2 threads, and the peers
// (plain reference RK2, Bullet btSoftBody, float vs double) on identical box lattices.
#include <sched.h>

#include <string>
#include <vector>

namespace physface {

/// Keeps the calling thread on one CPU while it lives, the same CPU for every instance in the
/// process (the one the first ran on). This VM's two vCPUs measured up to 1.4x apart in speed at
/// the same moment, and which one is slower changes (the host's other tenants), so the two sides
/// of a one-thread ratio must run on the same CPU. The OpenMP helper thread is started first,
/// unpinned, so two-thread runs outside an instance still get both CPUs.
class OneCpu {
 public:
  OneCpu();
  /// Pins to `cpu` instead (nothing is pinned if it is not in the thread's affinity mask).
  explicit OneCpu(int cpu);
  ~OneCpu();
  OneCpu(const OneCpu&) = delete;
  OneCpu& operator=(const OneCpu&) = delete;
  /// The CPU, or -1 where pinning failed (then nothing is pinned).
  static int cpu();
  /// The CPUs this process may run on, in order (at most `limit`).
  static std::vector<int> available(int limit);

 private:
  cpu_set_t saved_;
  bool pinned_ = false;
};

struct SpeedOptions {
  bool quick = false;
  std::string out_dir;  // CSV and markdown go here
  int max_refine = 3;   // scaling: face refined 0..max_refine times
};

/// The default face refined 0..max_refine times (midpoint subdivision): RK2 steps/s and ns per
/// spring evaluation on one thread pinned to each CPU in turn and on 2 threads (the speed-up
/// against the faster CPU), 1-vs-2-thread bit-identity; writes scaling.csv/.md.
std::string run_scaling(const SpeedOptions& options);

/// Box lattices (hexahedra with face cross-struts, bottom layer fixed) of ~6,500 and ~100,000
/// springs: physface RK2 (1 and 2 threads), the plain reference RK2, Bullet btSoftBody (when
/// built), and the float/double solver; writes peers.csv/.md and precision.csv.
std::string run_peers(const SpeedOptions& options);

}  // namespace physface
