// An output folder written whole or not at all: files go into a hidden sibling folder that is
// renamed to the final name when everything is in it, and removed if anything fails.
#pragma once

#include <filesystem>
#include <string>

namespace cdpr::cli {

class OutDir {
 public:
  /// Throws UsageError when `final_dir` exists and is not empty, or the sibling cannot be made.
  explicit OutDir(std::string final_dir);
  ~OutDir();
  OutDir(const OutDir&) = delete;
  OutDir& operator=(const OutDir&) = delete;

  /// Path of `name` inside the folder being written.
  std::string path(const std::string& name) const;
  /// Writes bytes to `name` (UsageError on failure).
  void write(const std::string& name, const std::string& bytes) const;
  /// Renames the folder into place; after this the destructor keeps it.
  void commit();

 private:
  std::filesystem::path final_, partial_;
  bool done_ = false;
};

}  // namespace cdpr::cli
