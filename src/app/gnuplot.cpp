#include "app/gnuplot.h"

#include <cstdlib>

namespace physface {

bool have_gnuplot() { return std::system("command -v gnuplot > /dev/null 2>&1") == 0; }

// appended, not concatenated from a literal: g++ 12 warns falsely (-Wrestrict) on "'" + std::string
std::string gp_quoted(const std::filesystem::path& p) {
  std::string q(1, '\'');
  q += p.string();
  q += '\'';
  return q;
}

bool run_gnuplot(const std::filesystem::path& script) {
  return std::system(("gnuplot " + gp_quoted(script) + " 2>/dev/null").c_str()) == 0;
}

}  // namespace physface
