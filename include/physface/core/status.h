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

/// Text quoted from a parser or a file made fit for a one-line message: line breaks and other
/// control characters as escapes (a newline as \n, BEL as \x07). Parsers quote the bytes they
/// stopped at, and those can be a newline.
inline std::string one_line(const std::string& text) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  out.reserve(text.size());
  for (unsigned char c : text) {
    if (c == '\n') out += "\\n";
    else if (c == '\r') out += "\\r";
    else if (c == '\t') out += "\\t";
    else if (c < 0x20 || c == 0x7f) { out += "\\x"; out += hex[c >> 4]; out += hex[c & 15]; }
    else out += static_cast<char>(c);
  }
  return out;
}

/// Thrown only inside the app layer to unwind to main() with exit code 2; modules return Status.
struct UsageError {
  std::string message;
};

}  // namespace physface
