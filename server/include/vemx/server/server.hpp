#pragma once
// vemx-server: accepts connections speaking the vemx protocol (proto/PROTOCOL.md) on a multi-threaded
// Boost.Asio io_context with C++20 coroutines, and serves trials, streams, reports and models.

#include <cstdint>
#include <memory>

#include "vemx/server/config.hpp"

namespace vemx::server {

constexpr const char* kServerVersion = "0.1.0";

class Server {
 public:
  /// Opens the data directory (trials.sqlite, the model store), seeds the default checkpoints, reads the
  /// token and binds the listening socket. Throws ConfigError (a non-loopback address without a token, an
  /// unreadable token file) or std::runtime_error (the port is taken, the data directory is unusable).
  explicit Server(ServerConfig config);
  ~Server();

  /// Serves until stop(); the calling thread is one of the io threads.
  void run();
  /// From any thread, also from a signal handler's thread: stops accepting, interrupts running trials
  /// (their partial reports are stored, marked interrupted), closes every connection, and makes run() return.
  void stop();
  /// The bound port (useful when the config asked for port 0).
  std::uint16_t port() const;

  struct Impl;  ///< defined in server.cpp

 private:
  std::unique_ptr<Impl> impl_;
};

/// Whether a host string names the loopback interface (127.0.0.0/8, ::1, localhost).
bool is_loopback(const std::string& host);

}  // namespace vemx::server
