#pragma once
// Content hashes of input files, for provenance records (the rig's extras).
#include <string>

#include "physface/core/status.h"

namespace physface {

/// The SHA-256 of the file's bytes as 64 lower-case hex digits (OpenSSL).
Status sha256_file(const std::string& path, std::string* hex);

}  // namespace physface
