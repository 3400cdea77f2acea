#pragma once
// Scratch directories and result files for tests that run the command line.
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

namespace physface::test {

/// An empty directory <tmp>/<group>/<name> (removed and made again).
inline std::string fresh_dir(const std::string& group, const std::string& name) {
  const std::filesystem::path d = std::filesystem::temp_directory_path() / group / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

inline nlohmann::json read_json(const std::string& path) {
  std::ifstream f(path);
  return nlohmann::json::parse(f);
}

}  // namespace physface::test
