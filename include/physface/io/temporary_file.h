#pragma once
// The temporary file every writer of a finished output uses: written next to its target, then
// renamed over it, so a reader sees the old file or the whole new one and a failure leaves none.
#include <filesystem>
#include <string>

namespace physface {

/// A hidden name beside `path` that no other writer in this process or another one uses at the
/// same time: DIR/.NAME.tmp-PID-N, then `suffix` (e.g. an extension an exporter reads).
std::filesystem::path temporary_sibling(const std::filesystem::path& path, const std::string& suffix = "");

}  // namespace physface
