#include "app/gnuplot.h"

#include <cstdlib>

#include "app/output_files.h"

namespace physface {

namespace {

// a word for /bin/sh: single-quoted, each ' written as '\''
std::string shell_quoted(const std::string& s) {
  std::string q(1, '\'');
  for (char c : s) {
    if (c == '\'') q += "'\\''";
    else q += c;
  }
  q += '\'';
  return q;
}

}  // namespace

bool have_gnuplot() { return std::system("command -v gnuplot > /dev/null 2>&1") == 0; }

// appended, not concatenated from a literal: g++ 12 warns falsely (-Wrestrict) on "'" + std::string
std::string gp_quoted(const std::string& s) {
  std::string q(1, '\'');
  q += s;
  q += '\'';
  return q;
}

bool plot_with_gnuplot(const std::filesystem::path& dir, const std::string& name, const std::string& script) {
  write_text_file_or_throw((dir / name).string(), script);
  const std::string command = "cd " + shell_quoted(dir.string()) + " && gnuplot " + shell_quoted(name) + " 2>/dev/null";
  return std::system(command.c_str()) == 0;
}

}  // namespace physface
