#pragma once
// The bench's plots: gnuplot scripts written next to their CSV files and run when gnuplot is on
// the PATH (scripts/setup installs it); without it the suites still write their tables.
#include <filesystem>
#include <string>

namespace physface {

/// True if a `gnuplot` command can be run.
bool have_gnuplot();

/// A string as a single-quoted gnuplot string (file names inside the scripts).
std::string gp_quoted(const std::string& s);

/// Writes `script` to dir/name (throws UsageError if it cannot be written) and runs gnuplot on it
/// from dir, so the script names its data and its PNG relative to its own directory and still
/// works after the directory is moved. True if gnuplot exited cleanly (its messages are discarded).
bool plot_with_gnuplot(const std::filesystem::path& dir, const std::string& name, const std::string& script);

}  // namespace physface
