#pragma once
// Running the physface executable (or any shell command) from a test: exit code and the combined
// stdout + stderr.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace physface::test {

struct CliRun {
  int code = -1;
  std::string output;  // stdout + stderr
};

inline CliRun run_shell(const std::string& cmd) {
  CliRun r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), p)) r.output += buf.data();
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// `physface ARGS` (the binary the tests were built with).
inline CliRun run_physface(const std::string& args) { return run_shell(std::string(PHYSFACE_BINARY) + " " + args); }

}  // namespace physface::test
