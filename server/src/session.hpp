#pragma once
// One TCP connection of vemx-server: the transport around a RequestHandler. A reader coroutine splits the
// byte stream into frames (checking each length prefix as soon as it arrives) and hands each payload to the
// handler, one at a time, in order; a writer coroutine writes whatever the connection's Outbox holds,
// responses first. Both run on the connection's strand. Private to the server library.

#include <utility>  // Boost 1.74's awaitable.hpp uses std::exchange without it

#include <boost/asio.hpp>
#include <boost/asio/ssl.hpp>

#include <functional>
#include <memory>

#include "vemx/proto/frame.hpp"
#include "vemx/server/request_handler.hpp"

namespace vemx::server {

class Session : public std::enable_shared_from_this<Session> {
 public:
  /// The largest frame a connection may send before its Hello (a Hello is a few bytes, a token at most
  /// this): 32 connections before Hello hold at most 2 MiB of partial frames, not 32 x max_frame_bytes.
  static constexpr std::uint32_t kMaxFrameBytesBeforeHello = 64 * 1024;
  /// `on_closed` is called once, on the session's strand, when the connection has closed. With `tls` the
  /// connection speaks TLS: its handshake comes first (within hello_timeout_s), and a client that opens in
  /// clear gets one plain TLS_REQUIRED frame instead.
  Session(boost::asio::ip::tcp::socket socket, boost::asio::ssl::context* tls, const RequestHandler& handler, const ServerConfig& config,
          std::function<void(const std::shared_ptr<Session>&)> on_closed);

  /// Starts the handshake (TLS), then the reader and the writer.
  void start();
  /// From any thread: the server is stopping. Everything owed is written, then a SHUTTING_DOWN error with
  /// request id 0 behind every queued event, then the connection closes.
  void say_goodbye();
  /// From any thread: closes at once, dropping what was not written.
  void close_now();

 private:
  boost::asio::awaitable<void> handshake(std::shared_ptr<Session> self);
  boost::asio::awaitable<void> reader(std::shared_ptr<Session> self);
  boost::asio::awaitable<void> writer(std::shared_ptr<Session> self);
  boost::asio::awaitable<void> idle_watch(std::shared_ptr<Session> self);
  /// Queues an error, then closes once everything owed is written: the stream cannot be trusted any more.
  /// With `after_telemetry` the error goes behind every queued event (the server's goodbye).
  void fatal(wire::ErrorCode code, const std::string& message, bool after_telemetry = false);
  void begin_closing();
  void close();  ///< on the strand
  /// The connection has said Hello, or closed before: it no longer counts as a connection before Hello.
  void leave_before_hello();

  boost::asio::ip::tcp::socket socket_;
  std::unique_ptr<boost::asio::ssl::stream<boost::asio::ip::tcp::socket&>> tls_;  ///< over socket_; null: plain TCP
  boost::asio::steady_timer wake_;
  boost::asio::steady_timer idle_timer_;
  boost::asio::steady_timer drained_;                    ///< the reader waits on it while too many answer bytes are unwritten
  std::chrono::steady_clock::time_point last_activity_;  ///< the last byte read or written
  boost::asio::steady_timer hello_timer_;                ///< closes a connection that does not say Hello in time
  bool before_hello_ = true;
  bool handshake_done_ = false;  ///< TLS's, or at once in clear: the reader and the writer run
  const RequestHandler& handler_;
  const ServerConfig& config_;
  std::function<void(const std::shared_ptr<Session>&)> on_closed_;
  proto::FrameDecoder decoder_;
  ConnectionState state_;
  bool closing_ = false;  ///< no more requests are read; close once everything owed is written
  bool closed_ = false;
};

}  // namespace vemx::server
