#pragma once
// A fresh folder under the system's temporary directory for one test, removed with everything in it when the
// test ends.

#include <stdlib.h>

#include <filesystem>
#include <string>

namespace vemx::test {

struct TempDir {
  std::filesystem::path path;
  /// `prefix` names the folder ("vemx-plan-test"), so that one left behind says whose it was.
  explicit TempDir(const std::string& prefix) {
    std::string pattern = (std::filesystem::temp_directory_path() / (prefix + "-XXXXXX")).string();
    path = ::mkdtemp(pattern.data());
  }
  ~TempDir() { std::filesystem::remove_all(path); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

}  // namespace vemx::test
