#pragma once
// Shared pieces of the libFuzzer harnesses: the input as a file (the loaders read paths, and a
// path is how users reach them), the one-line rule for error messages, and the default face.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "physface/app/session.h"
#include "physface/core/status.h"

namespace fuzz {

// a finding: libFuzzer reports the input that led here (a trap, not an exception, so no code
// under test can swallow it)
[[noreturn]] inline void fail(const char* why) {
  std::fprintf(stderr, "fuzz invariant broken: %s\n", why);
  __builtin_trap();
}

// every error is one line that names the file
inline void check_error(const physface::Status& s, const std::string& path) {
  if (s) return;
  if (s.message.empty()) fail("an error without a message");
  if (s.message.find('\n') != std::string::npos) fail("an error message of more than one line");
  if (s.message.find(path) == std::string::npos && s.message.find("fuzz") == std::string::npos)
    fail("an error message that does not name the file");
}

// the scratch file an input is written to, in $TMPDIR (tmpfs under /dev/shm when it exists)
inline std::string scratch_path(const char* name) {
  const char* dir = std::getenv("TMPDIR");
  std::string base = dir && *dir ? dir : (access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp");
  return base + "/physface-fuzz-" + std::to_string(getpid()) + "-" + name;
}

inline void write_input(const std::string& path, std::string_view bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) fail("cannot write the scratch file");
  if (!bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) fail("short write of the scratch file");
  std::fclose(f);
}

// the default face with its muscles and FACS table, loaded once per process
inline const physface::World& default_world() {
  static physface::World* world = [] {
    auto* w = new physface::World;
    if (physface::Status s = physface::load_world("face", {}, w); !s) {
      std::fprintf(stderr, "fuzz: cannot load the default face: %s (set PHYSFACE_ASSETS)\n", s.message.c_str());
      std::exit(1);
    }
    return w;
  }();
  return *world;
}

}  // namespace fuzz

namespace fuzz {

// resolved controls must be what apply_controls expects: one finite contraction per muscle in
// 0..1, a finite jaw angle in the rig's range
inline void check_controls(const physface::World& w, const physface::Controls& c) {
  if (static_cast<physface::Index>(c.contraction.size()) != w.rig.n_muscles()) fail("a contraction count that is not the rig's");
  for (double v : c.contraction)
    if (!(v >= 0 && v <= 1)) fail("a contraction outside 0..1");
  if (!(c.jaw_deg >= w.rig.jaw.min_deg && c.jaw_deg <= w.rig.jaw.max_deg) && !(c.jaw_deg == 0 && !w.rig.jaw.enabled))
    fail("a jaw angle outside the rig's range");
}

// a request resolved against the default face: an error is one line, a success valid controls
inline void check_request(const physface::World& w, const physface::FacsTable& facs, const physface::ControlRequest& r) {
  physface::Controls c;
  const physface::Status s = physface::resolve_controls(w.rig, facs, r, &c);
  if (!s) {
    if (s.message.empty() || s.message.find('\n') != std::string::npos) fail("a control error that is not one line");
    return;
  }
  check_controls(w, c);
}

}  // namespace fuzz
