#pragma once
// Output files written so that a failure leaves nothing half-written: a file goes through a
// temporary sibling and a rename, a directory of results through a hidden staging directory
// moved into place when everything in it is complete (the analysis commands and `bench -o`).
#include <string>

#include "physface/core/status.h"

namespace physface {

/// Writes `text` to path through a temporary file in the same directory and a rename.
Status write_text_file(const std::string& path, const std::string& text);

/// write_text_file, throwing UsageError with its message on failure.
void write_text_file_or_throw(const std::string& path, const std::string& text);

/// An output file's directory exists and is writable and the path is not a directory: checked
/// before any work is done (throws UsageError naming the path).
void check_output_directory(const std::string& path);

/// check_output_directory, and the extension is a mesh format write_mesh writes.
void check_output_path(const std::string& path);

/// Throws UsageError if the second output of a command is the same file as the first (one would
/// silently replace the other): "--summary-json out.obj: the same file as the output out.obj".
void check_distinct_outputs(const std::string& first, const std::string& second, const std::string& option);

/// An output directory written in a hidden staging directory next to it and moved into place by
/// commit(); destroyed uncommitted (an error) it removes everything it wrote.
class StagedDirectory {
 public:
  /// Throws UsageError when the parent directory does not exist or is not writable, when
  /// final_dir exists and is not a directory, or when the staging directory cannot be created.
  explicit StagedDirectory(const std::string& final_dir);
  ~StagedDirectory();
  StagedDirectory(const StagedDirectory&) = delete;
  StagedDirectory& operator=(const StagedDirectory&) = delete;
  /// Path of a file inside the staging directory (sub-directories are created).
  std::string path(const std::string& relative) const;
  /// The staging directory itself (absolute).
  const std::string& staging_dir() const { return stage_; }
  /// Moves the staged files into the final directory (replacing files of the same name).
  void commit();
  const std::string& final_dir() const { return final_; }

 private:
  std::string final_, stage_;
  bool committed_ = false;
};

}  // namespace physface
