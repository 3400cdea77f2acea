#pragma once
// The bench's plots: gnuplot scripts written next to their CSV files and run when gnuplot is on
// the PATH (scripts/setup installs it); without it the suites still write their tables.
#include <filesystem>
#include <string>

namespace physface {

/// True if a `gnuplot` command can be run.
bool have_gnuplot();

/// A path as a single-quoted gnuplot string.
std::string gp_quoted(const std::filesystem::path& p);

/// Runs a gnuplot script; true if gnuplot exited cleanly (its messages are discarded).
bool run_gnuplot(const std::filesystem::path& script);

}  // namespace physface
