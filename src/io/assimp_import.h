#pragma once
// assimp's importer in a child process with a time limit, for the formats without a reader of our own.
#include <string>

#include "physface/core/status.h"
#include "physface/io/mesh_readers.h"

namespace physface {

/// Imports `path` with assimp in a forked child; a crash, abort or a run beyond `time_limit_s` in the
/// child is returned as an error naming the file. The reply is checked before use.
Status import_with_assimp(const std::string& path, double time_limit_s, RawMesh* mesh);

}  // namespace physface
