// Output files that a failure leaves complete or absent (see output_files.h).
#include "app/output_files.h"
#include "physface/io/mesh_io.h"
#include "physface/io/temporary_file.h"

#include <unistd.h>

#include <filesystem>

namespace physface {

namespace fs = std::filesystem;

Status write_text_file(const std::string& path, const std::string& text) { return write_file_atomically(path, text); }

// an output file's directory exists and is writable: checked before any work is done
void check_output_directory(const std::string& path) {
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw UsageError{path + ": the directory " + dir.string() + " does not exist"};
  if (access(dir.c_str(), W_OK) != 0) throw UsageError{path + ": the directory " + dir.string() + " is not writable"};
  if (fs::is_directory(p, ec)) throw UsageError{path + ": is a directory"};
}

void check_output_path(const std::string& path) {
  check_output_directory(path);
  const fs::path p(path);
  bool ok_ext = false;
  std::string ext = p.extension().string();
  for (const auto& e : mesh_output_extensions()) ok_ext = ok_ext || e == ext;
  if (!ok_ext) throw UsageError{path + ": unknown mesh format '" + ext + "' (use .obj, .ply or .stl)"};
}

void check_distinct_outputs(const std::string& first, const std::string& second, const std::string& option) {
  std::error_code ea, eb;
  const auto a = std::filesystem::weakly_canonical(first, ea), b = std::filesystem::weakly_canonical(second, eb);
  if ((!ea && !eb && a == b) || first == second)
    throw UsageError{option + " " + second + ": the same file as the output " + first + " (one would replace the other)"};
}

void write_text_file_or_throw(const std::string& path, const std::string& text) {
  if (Status s = write_text_file(path, text); !s) throw UsageError{s.message};
}

StagedDirectory::StagedDirectory(const std::string& final_dir) : final_(final_dir) {
  fs::path p = fs::absolute(final_dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  final_ = p.string();
  const fs::path parent = p.parent_path();
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) throw UsageError{final_dir + ": the directory " + parent.string() + " does not exist"};
  if (access(parent.c_str(), W_OK) != 0) throw UsageError{final_dir + ": the directory " + parent.string() + " is not writable"};
  if (fs::exists(p, ec) && !fs::is_directory(p, ec)) throw UsageError{final_dir + ": exists and is not a directory"};
  // appended piece by piece (see temporary_sibling)
  std::string stage_name = ".";
  stage_name += p.filename().string();
  stage_name += ".partial-";
  stage_name += std::to_string(getpid());
  stage_ = (parent / stage_name).string();
  fs::remove_all(stage_, ec);
  fs::create_directories(stage_, ec);
  if (ec) throw UsageError{final_dir + ": cannot create a staging directory (" + ec.message() + ")"};
}

StagedDirectory::~StagedDirectory() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(stage_, ec);
}

std::string StagedDirectory::path(const std::string& relative) const {
  const fs::path p = fs::path(stage_) / relative;
  std::error_code ec;
  fs::create_directories(p.parent_path(), ec);
  return p.string();
}

void StagedDirectory::commit() {
  std::error_code ec;
  if (!fs::exists(final_, ec)) {
    fs::rename(stage_, final_, ec);
    if (ec) throw UsageError{final_ + ": cannot move the results into place (" + ec.message() + ")"};
    committed_ = true;
    return;
  }
  // an existing directory: move each staged entry in, replacing what has the same name
  for (const auto& e : fs::directory_iterator(stage_, ec)) {
    const fs::path target = fs::path(final_) / e.path().filename();
    fs::remove_all(target, ec);
    fs::rename(e.path(), target, ec);
    if (ec) throw UsageError{target.string() + ": cannot move into place (" + ec.message() + ")"};
  }
  fs::remove_all(stage_, ec);
  committed_ = true;
}

}  // namespace physface
