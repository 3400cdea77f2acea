#pragma once
// The temporary file every writer of a finished output uses: written next to its target, then
// renamed over it, so a reader sees the old file or the whole new one and a failure leaves none.
#include <filesystem>
#include <string>
#include <string_view>

#include "physface/core/status.h"

namespace physface {

/// A hidden name beside `path` that no other writer in this process or another one uses at the
/// same time: DIR/.NAME.tmp-PID-N, then `suffix` (e.g. an extension an exporter reads).
std::filesystem::path temporary_sibling(const std::filesystem::path& path, const std::string& suffix = "");

/// Writes `bytes` to `path` all or nothing: into a temporary sibling, flushed and closed, checked,
/// then renamed over the target. A failure at any step (the directory, the disk filling up on the
/// last block, the rename) removes the temporary and leaves the target as it was. The message
/// starts with `path`.
Status write_file_atomically(const std::string& path, std::string_view bytes);

}  // namespace physface
