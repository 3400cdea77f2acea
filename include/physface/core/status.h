#pragma once
// User and data errors travel as values, never as exceptions across modules.
#include <string>
#include <utility>

namespace physface {

/// Outcome of an operation that can fail because of its input (a file, a scene value, a control).
struct Status {
  bool ok = true;
  std::string message;  // one line: names the file, the field and what is wrong

  static Status success() { return {}; }
  static Status error(std::string why) { return {false, std::move(why)}; }
  explicit operator bool() const { return ok; }
};

/// Thrown only inside the app layer to unwind to main() with exit code 2; modules return Status.
struct UsageError {
  std::string message;
};

}  // namespace physface
