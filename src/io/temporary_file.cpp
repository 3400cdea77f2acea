#include "physface/io/temporary_file.h"

#include <unistd.h>

#include <atomic>

namespace physface {

std::filesystem::path temporary_sibling(const std::filesystem::path& path, const std::string& suffix) {
  static std::atomic<unsigned> counter{0};
  // appended piece by piece: `"." + std::string&&` trips a false -Wrestrict in GCC 12's libstdc++
  std::string name = ".";
  name += path.filename().string();
  name += ".tmp-";
  name += std::to_string(::getpid());
  name += '-';
  name += std::to_string(counter.fetch_add(1));
  name += suffix;
  return (path.has_parent_path() ? path.parent_path() : std::filesystem::path(".")) / name;
}

}  // namespace physface
