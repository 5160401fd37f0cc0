#include "session.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "vemx/fields/fields.hpp"
#include "vemx/server/errors.hpp"

namespace vemx::server {

namespace asio = boost::asio;
using asio::ip::tcp;

Session::Session(tcp::socket socket, asio::ssl::context* tls, const RequestHandler& handler, const ServerConfig& config,
                 std::function<void(const std::shared_ptr<Session>&)> on_closed)
    : socket_(std::move(socket)),
      tls_(tls ? std::make_unique<asio::ssl::stream<tcp::socket&>>(socket_, *tls) : nullptr),
      wake_(socket_.get_executor()),
      idle_timer_(socket_.get_executor()),
      drained_(socket_.get_executor()),
      last_activity_(std::chrono::steady_clock::now()),
      hello_timer_(socket_.get_executor()),
      handler_(handler),
      config_(config),
      on_closed_(std::move(on_closed)),
      decoder_(std::min(config.max_frame_bytes, kMaxFrameBytesBeforeHello)) {}

void Session::start() {
  std::weak_ptr<Session> weak = shared_from_this();
  state_.outbox = std::make_shared<Outbox>(std::size_t(config_.subscriber_queue), [weak] {
    if (auto self = weak.lock()) asio::post(self->socket_.get_executor(), [self] { self->wake_.cancel(); });
  });
  wake_.expires_at(std::chrono::steady_clock::time_point::max());
  // A connection that holds a place without saying Hello (or sends a byte a second) is closed in time.
  hello_timer_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(config_.hello_timeout_s)));
  hello_timer_.async_wait([weak](boost::system::error_code ec) {
    auto self = weak.lock();
    if (ec || !self || self->closing_ || self->closed_ || self->state_.hello_done) return;
    if (!self->handshake_done_) return self->close();  // no writer to say it through yet
    self->fatal(wire::HELLO_REQUIRED, "hello: none within " + fields::format_number(self->config_.hello_timeout_s) + " s; the connection is closed");
  });
  asio::co_spawn(socket_.get_executor(), handshake(shared_from_this()), asio::detached);
}

asio::awaitable<void> Session::handshake(std::shared_ptr<Session> self) {
  if (tls_) {
    // A TLS record starts with 0x16 (handshake); a vemx frame's first byte is its length's highest byte,
    // 0 or 1 under any max_frame_bytes a server accepts. So a client that opens in clear is told in clear.
    std::uint8_t first = 0;
    boost::system::error_code ec;
    co_await socket_.async_receive(asio::buffer(&first, 1), tcp::socket::message_peek, asio::redirect_error(asio::use_awaitable, ec));
    if (ec || closed_) {
      close();
      co_return;
    }
    if (first != 0x16) {
      wire::Envelope e;
      e.mutable_error()->set_code(wire::TLS_REQUIRED);
      e.mutable_error()->set_message("this port speaks TLS: connect with TLS (vemx --tls, python3 -m vemx --tls)");
      const std::string frame = proto::encode_frame(e, config_.max_frame_bytes);
      co_await asio::async_write(socket_, asio::buffer(frame), asio::redirect_error(asio::use_awaitable, ec));
      // Hang up only once the client has: closing with its Hello unread would reset the connection, and a
      // reset can discard the error before the client reads it. The hello timer bounds the wait.
      socket_.shutdown(tcp::socket::shutdown_send, ec);
      std::vector<char> sink(4096);
      while (!ec && !closed_) co_await socket_.async_read_some(asio::buffer(sink), asio::redirect_error(asio::use_awaitable, ec));
      close();
      co_return;
    }
    co_await tls_->async_handshake(asio::ssl::stream_base::server, asio::redirect_error(asio::use_awaitable, ec));
    if (ec || closed_) {
      if (ec) spdlog::debug("TLS handshake failed: {}", ec.message());
      close();
      co_return;
    }
  }
  handshake_done_ = true;
  asio::co_spawn(socket_.get_executor(), reader(self), asio::detached);
  asio::co_spawn(socket_.get_executor(), writer(self), asio::detached);
  if (config_.idle_timeout_s > 0) asio::co_spawn(socket_.get_executor(), idle_watch(self), asio::detached);
}

asio::awaitable<void> Session::idle_watch([[maybe_unused]] std::shared_ptr<Session> self) {
  const auto idle = std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(config_.idle_timeout_s));
  while (!closed_ && !closing_) {
    idle_timer_.expires_at(last_activity_ + idle);
    boost::system::error_code ec;
    co_await idle_timer_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
    if (closed_ || closing_) co_return;
    if (std::chrono::steady_clock::now() - last_activity_ >= idle) {
      fatal(wire::IDLE_TIMEOUT, "idle: nothing either way for " + fields::format_number(config_.idle_timeout_s) + " s; the connection is closed");
      // A client that reads nothing leaves the writer blocked, so the error may never go out: hang up anyway.
      idle_timer_.expires_after(std::chrono::seconds(5));
      co_await idle_timer_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
      if (!closed_) close();
      co_return;
    }
  }
}

void Session::say_goodbye() {
  asio::post(socket_.get_executor(), [self = shared_from_this()] {
    if (!self->handshake_done_) return self->close();
    if (!self->closed_ && !self->closing_) self->fatal(wire::SHUTTING_DOWN, "the server is stopping", true);
  });
}

void Session::close_now() {
  asio::post(socket_.get_executor(), [self = shared_from_this()] { self->close(); });
}

void Session::close() {
  if (closed_) return;
  closed_ = true;
  leave_before_hello();
  hello_timer_.cancel();
  idle_timer_.cancel();
  drained_.cancel();
  handler_.close(state_);
  state_.outbox->close();
  boost::system::error_code ec;
  socket_.shutdown(tcp::socket::shutdown_both, ec);
  socket_.close(ec);
  wake_.cancel();
  on_closed_(shared_from_this());
}

/// `self` keeps the session alive while the coroutine runs.
asio::awaitable<void> Session::reader([[maybe_unused]] std::shared_ptr<Session> self) {
  std::vector<char> buffer(64 * 1024);
  for (;;) {
    boost::system::error_code ec;
    std::size_t n = 0;
    if (tls_)
      n = co_await tls_->async_read_some(asio::buffer(buffer), asio::redirect_error(asio::use_awaitable, ec));
    else
      n = co_await socket_.async_read_some(asio::buffer(buffer), asio::redirect_error(asio::use_awaitable, ec));
    last_activity_ = std::chrono::steady_clock::now();
    if (ec) {
      if (ec == asio::error::eof && decoder_.mid_frame() && !closed_) {
        fatal(wire::TRUNCATED_FRAME, "frame: the connection ended inside a frame");
      } else if (!closing_) {
        close();
      }
      co_return;
    }
    decoder_.feed(buffer.data(), n);
    try {
      while (!closing_) {
        // Backpressure, before each request: while the client leaves this many answer bytes unread, its
        // next request waits (in the decoder, the socket's buffers, then the client's), so pipelined
        // downloads hold a bound, not their sum.
        while (!closed_ && !closing_ && state_.outbox->outstanding_response_bytes() > config_.max_outstanding_answer_bytes) {
          drained_.expires_after(std::chrono::seconds(1));  // woken by each write; the timeout is a safety net
          co_await drained_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
        }
        if (closed_ || closing_) co_return;
        auto payload = decoder_.next();
        if (!payload) break;
        handler_.handle_payload(*payload, state_);
        if (state_.hello_done) leave_before_hello();
        if (state_.close_after_answers) begin_closing();
      }
    } catch (const proto::FrameError& e) {  // a length prefix over the limit
      fatal(wire_code(e), before_hello_ ? std::string(e.what()) + " before Hello" : std::string(e.what()));
    }
    if (closing_) co_return;
  }
}

asio::awaitable<void> Session::writer([[maybe_unused]] std::shared_ptr<Session> self) {
  std::vector<std::string> frames;
  std::vector<asio::const_buffer> buffers;
  while (!closed_) {
    frames.clear();
    if (!state_.outbox->take(frames)) {
      if (closing_) {  // everything owed is written: now hang up
        close();
        co_return;
      }
      boost::system::error_code ec;
      co_await wake_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
      continue;
    }
    buffers.clear();
    for (const auto& f : frames) buffers.push_back(asio::buffer(f));
    boost::system::error_code ec;
    if (tls_)
      co_await asio::async_write(*tls_, buffers, asio::redirect_error(asio::use_awaitable, ec));
    else
      co_await asio::async_write(socket_, buffers, asio::redirect_error(asio::use_awaitable, ec));
    last_activity_ = std::chrono::steady_clock::now();
    if (ec) {
      close();
      co_return;
    }
    drained_.cancel();
  }
}

void Session::leave_before_hello() {
  if (!before_hello_) return;
  before_hello_ = false;
  decoder_.set_max_frame_bytes(config_.max_frame_bytes);
  --handler_.server().connections_before_hello;
}

void Session::fatal(wire::ErrorCode code, const std::string& message, bool after_telemetry) {
  spdlog::debug("connection closed: {}", message);
  if (after_telemetry) {
    wire::Envelope e;
    e.mutable_error()->set_code(code);
    e.mutable_error()->set_message(message);
    state_.outbox->push_telemetry(proto::encode_frame(e, config_.max_frame_bytes), nullptr, true);
  } else {
    handler_.error(state_, 0, code, message);
  }
  begin_closing();
}

void Session::begin_closing() {
  closing_ = true;
  asio::post(socket_.get_executor(), [self = shared_from_this()] { self->wake_.cancel(); });
}

}  // namespace vemx::server
