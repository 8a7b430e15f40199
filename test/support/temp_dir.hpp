// A fresh directory for one test (mkdtemp under the system's temporary directory), removed with
// everything in it when the object goes. Tests only.
#pragma once

#include <stdlib.h>

#include <filesystem>
#include <string>

namespace cdpr::test {

class TempDir {
 public:
  /// `prefix` names the directory (prefix + 6 random characters), so a leftover tells its test.
  explicit TempDir(const std::string& prefix) {
    std::string t = (std::filesystem::temp_directory_path() / (prefix + "XXXXXX")).string();
    if (::mkdtemp(t.data()) != nullptr) path_ = t;
  }
  ~TempDir() {
    std::error_code ec;
    if (!path_.empty()) std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  /// Empty when the directory could not be made.
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

}  // namespace cdpr::test
