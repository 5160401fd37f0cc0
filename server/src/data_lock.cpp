#include "vemx/server/data_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace vemx::server {

namespace {

std::string host_name() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0) return "";
  return name;
}

/// The lock file's words, "PID HOST", as the holder wrote them; empty when it has not yet.
std::string holder_of(int fd) {
  char text[512] = {};
  const ssize_t n = ::pread(fd, text, sizeof text - 1, 0);
  std::string holder = n > 0 ? std::string(text, std::size_t(n)) : "";
  while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
  return holder;
}

/// "PID 1234" or "PID 1234 on host lab2", from the lock file's words.
std::string describe(const std::string& holder) {
  if (holder.empty()) return "a process that has not written its PID yet";
  const auto space = holder.find(' ');
  const std::string pid = holder.substr(0, space);
  const std::string host = space == std::string::npos ? "" : holder.substr(space + 1);
  return "PID " + pid + (host.empty() || host == host_name() ? "" : " on host " + host);
}

}  // namespace

DataDirLock::DataDirLock(const std::filesystem::path& data_dir) {
  std::error_code ec;
  std::filesystem::create_directories(data_dir, ec);
  const std::filesystem::path file = data_dir / kFileName;
  // Close-on-exec: a process the server starts must not inherit the lock and outlive it with it.
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error("data: cannot create the lock file '" + file.string() + "': " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    const std::string holder = error == EWOULDBLOCK ? holder_of(fd_) : "";
    ::close(fd_);
    fd_ = -1;
    if (error != EWOULDBLOCK) throw std::runtime_error("data: cannot lock '" + file.string() + "': " + std::strerror(error));
    throw DataDirInUse("data: '" + data_dir.string() + "' is in use by another vemx-server (" + describe(holder) +
                       "); stop that server first, or give this one another --data");
  }
  // The PID only tells a second server who holds the lock: a full disk that refuses it costs that word, not
  // the start (the lock is the flock, not the file's contents).
  const std::string holder = std::to_string(::getpid()) + " " + host_name() + "\n";
  const bool written = ::ftruncate(fd_, 0) == 0 && ::pwrite(fd_, holder.data(), holder.size(), 0) == ssize_t(holder.size());
  (void)written;
}

DataDirLock::~DataDirLock() {
  if (fd_ >= 0) ::close(fd_);  // lets go of the lock; the file stays (removing it would race the next server's open)
}

}  // namespace vemx::server
