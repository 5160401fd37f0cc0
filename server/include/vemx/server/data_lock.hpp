#pragma once
// One server per data directory: DATA/vemx-server.lock, held with flock() for as long as the server runs, names
// the process holding it. The kernel lets go of the lock when that process ends however it ends (kill -9
// included), so a crash leaves the file but never a lock that blocks the next start.

#include <filesystem>
#include <stdexcept>
#include <string>

namespace vemx::server {

/// Another process holds the data directory: what() names the directory and that process.
class DataDirInUse : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class DataDirLock {
 public:
  static constexpr const char* kFileName = "vemx-server.lock";
  /// Creates `data_dir` if needed and takes its lock, writing this process's PID and host into the file.
  /// Throws DataDirInUse when another process (or another DataDirLock of this one) holds it, and
  /// std::runtime_error when the lock file cannot be created.
  explicit DataDirLock(const std::filesystem::path& data_dir);
  ~DataDirLock();
  DataDirLock(const DataDirLock&) = delete;
  DataDirLock& operator=(const DataDirLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace vemx::server
