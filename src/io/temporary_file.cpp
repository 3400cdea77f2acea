#include "physface/io/temporary_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>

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

Status write_file_atomically(const std::string& path, std::string_view bytes) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path tmp = temporary_sibling(target);
  std::error_code ec;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return Status::error(path + ": cannot be written (" + std::strerror(errno) + ")");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    // the last buffered block is written by close(): check after it, not before
    out.close();
    if (!out) {
      fs::remove(tmp, ec);
      return Status::error(path + ": writing failed (disk full or over a file size limit?)");
    }
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    return Status::error(path + ": cannot be moved into place (" + ec.message() + ")");
  }
  return Status::success();
}

}  // namespace physface
