#pragma once
// `physface bench --suite analysis`: frames per second of the facial analysis (T&W90 §6) at
// 256x256 with every feature contour, stage by stage, on a synthetic happiness sequence (noise 5,
// head translation 5 px), with the paper's tracking procedure (each frame from the previous
// equilibrium, largest-motion convergence test) as the baseline measured in the same run.
#include <string>

namespace physface {

/// Runs the benchmark (Google Benchmark; `quick`: shorter) and returns a markdown table; writes
/// analysis.md and analysis.json into out_dir when it is not empty.
std::string run_analysis_bench(bool quick, const std::string& out_dir);

}  // namespace physface
