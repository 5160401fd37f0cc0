#include "vemx/server/server.hpp"

#include <utility>  // Boost 1.74's awaitable.hpp uses std::exchange without it

#include <openssl/ssl.h>
#include <openssl/x509.h>
#include <spdlog/spdlog.h>
#include <boost/asio.hpp>
#include <boost/asio/ssl.hpp>

#include <atomic>
#include <functional>
#include <mutex>
#include <set>
#include <thread>

#include "session.hpp"
#include "vemx/server/request_handler.hpp"

namespace vemx::server {

namespace asio = boost::asio;
using asio::ip::tcp;
using Clock = std::chrono::steady_clock;

bool is_loopback(const std::string& host) {
  if (host == "localhost") return true;
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(host, ec);
  return !ec && address.is_loopback();
}

/// The listener and the lifetime of the connections; what the requests need is in `state`, what they do in
/// `handler`, the transport of each connection in its Session.
/// The server's TLS context: TLS 1.2 or newer, the certificate chain and its key from PEM files.
std::unique_ptr<asio::ssl::context> make_tls_context(const ServerConfig& config) {
  if (!uses_tls(config)) return nullptr;
  require_private_file(config.tls_key_file, "tls_key_file");
  auto context = std::make_unique<asio::ssl::context>(asio::ssl::context::tls_server);
  context->set_options(asio::ssl::context::default_workarounds | asio::ssl::context::single_dh_use);
  SSL_CTX_set_min_proto_version(context->native_handle(), TLS1_2_VERSION);  // (OpenSSL 3's way; the no_tlsv1* options are deprecated)
  boost::system::error_code ec;
  context->use_certificate_chain_file(config.tls_cert_file.string(), ec);
  if (ec) throw ConfigError("tls_cert_file: cannot load '" + config.tls_cert_file.string() + "' as a PEM certificate chain: " + ec.message());
  context->use_private_key_file(config.tls_key_file.string(), asio::ssl::context::pem, ec);
  const bool mismatch = ec ? ERR_GET_REASON(ec.value()) == X509_R_KEY_VALUES_MISMATCH : SSL_CTX_check_private_key(context->native_handle()) != 1;
  if (mismatch)
    throw ConfigError("tls_key_file: '" + config.tls_key_file.string() + "' is not the key of the certificate in '" + config.tls_cert_file.string() +
                      "'");
  if (ec) throw ConfigError("tls_key_file: cannot load '" + config.tls_key_file.string() + "' as a PEM private key: " + ec.message());
  return context;
}

struct Server::Impl {
  explicit Impl(ServerConfig c) : state(std::move(c)), handler(state), tls(make_tls_context(state.config)), acceptor(io) {
    // Open the listening socket last, so that a refused start leaves nothing bound.
    const ServerConfig& config = state.config;
    boost::system::error_code ec;
    const auto address = asio::ip::make_address(config.listen_host == "localhost" ? "127.0.0.1" : config.listen_host, ec);
    if (ec) throw ConfigError("listen: '" + config.listen_host + "' is not an IP address");
    const tcp::endpoint endpoint(address, std::uint16_t(config.listen_port));
    acceptor.open(endpoint.protocol());
    acceptor.set_option(tcp::acceptor::reuse_address(true));
    acceptor.bind(endpoint, ec);
    if (ec) throw std::runtime_error("listen: cannot bind " + config.listen_host + ":" + std::to_string(config.listen_port) + ": " + ec.message());
    acceptor.listen(asio::socket_base::max_listen_connections);
  }

  asio::awaitable<void> accept_loop();
  std::set<std::shared_ptr<Session>> open_sessions() {
    std::lock_guard lock(sessions_mutex);
    return sessions;
  }

  ServerState state;
  RequestHandler handler;
  std::unique_ptr<asio::ssl::context> tls;  ///< null: plain TCP
  asio::io_context io;
  tcp::acceptor acceptor;
  std::atomic<bool> stopping{false};
  std::mutex sessions_mutex;
  std::set<std::shared_ptr<Session>> sessions;
};

asio::awaitable<void> Server::Impl::accept_loop() {
  // A failing accept (no file descriptors left) backs off instead of spinning, and a burst of failures or
  // of refused connections is logged with its count at most every 10 s.
  asio::steady_timer backoff(io);
  std::uint64_t failures = 0, refused = 0;
  std::string last_failure;  // the last accept error's text: "Too many open files"
  auto last_log = Clock::now() - std::chrono::hours(1);
  auto log_burst = [&] {
    if ((failures == 0 && refused == 0) || Clock::now() - last_log < std::chrono::seconds(10)) return;
    if (failures) spdlog::warn("accept failed {} time(s) ({}); backing off 100 ms each time", failures, last_failure);
    if (refused)
      spdlog::warn("{} connection(s) closed at once: max_connections {} or max_connections_before_hello {} reached", refused,
                   state.config.max_connections, state.config.max_connections_before_hello);
    failures = refused = 0;
    last_log = Clock::now();
  };
  while (!stopping) {
    boost::system::error_code ec;
    tcp::socket socket = co_await acceptor.async_accept(asio::make_strand(io), asio::redirect_error(asio::use_awaitable, ec));
    if (ec) {
      if (stopping || ec == asio::error::operation_aborted) co_return;
      ++failures;
      last_failure = ec.message();
      log_burst();
      backoff.expires_after(std::chrono::milliseconds(100));
      co_await backoff.async_wait(asio::redirect_error(asio::use_awaitable, ec));
      continue;
    }
    if (state.connections >= state.config.max_connections || state.connections_before_hello >= state.config.max_connections_before_hello) {
      ++refused;  // closed before a byte is read: a flood of connections holds nothing
      log_burst();
      socket.close(ec);
      continue;
    }
    log_burst();
    socket.set_option(tcp::no_delay(true), ec);
    auto session = std::make_shared<Session>(std::move(socket), tls.get(), handler, state.config, [this](const std::shared_ptr<Session>& closed) {
      --state.connections;
      std::lock_guard lock(sessions_mutex);
      sessions.erase(closed);
    });
    {
      std::lock_guard lock(sessions_mutex);
      sessions.insert(session);
    }
    ++state.connections;
    ++state.connections_before_hello;  // until it says Hello or closes (Session)
    session->start();
  }
}

Server::Server(ServerConfig config) {
  if (!is_loopback(config.listen_host) && config.token_file.empty())
    throw ConfigError("listen: " + config.listen_host + " is not a loopback address; a server reachable from other machines needs --token-file");
  if (!is_loopback(config.listen_host) && !uses_tls(config) && !config.insecure)
    throw ConfigError("listen: " + config.listen_host +
                      " is not a loopback address; the token would cross the network in clear: give --tls-cert and --tls-key, or --insecure "
                      "where the port is reachable only from this machine (e.g. a container's port published on 127.0.0.1)");
  impl_ = std::make_unique<Impl>(std::move(config));
}

Server::~Server() {
  stop();
  impl_->state.manager.shutdown();
}

void Server::run() {
  Impl& s = *impl_;
  asio::co_spawn(s.io, s.accept_loop(), asio::detached);
  spdlog::info("vemx-server {} listening on {}:{}{} ({} trial workers, data in {})", kServerVersion, s.state.config.listen_host, port(),
               s.tls ? " (TLS)" : "", s.state.manager.workers(), s.state.config.data_dir.string());
  std::vector<std::thread> threads;
  for (int i = 1; i < s.state.config.io_threads; ++i) threads.emplace_back([&] { s.io.run(); });
  s.io.run();
  for (auto& t : threads) t.join();
}

void Server::stop() {
  Impl& s = *impl_;
  if (s.stopping.exchange(true)) return;
  spdlog::info("stopping: interrupting running trials");
  s.state.manager.shutdown();  // partial reports stored first, while connections still stand
  // Every connection gets what it is owed (the end events of the interrupted trials among it) and a
  // SHUTTING_DOWN error, then closes; the loop ends when all have closed, or after two seconds.
  asio::post(s.io, [&s] {
    boost::system::error_code ec;
    s.acceptor.close(ec);
    for (const auto& session : s.open_sessions()) session->say_goodbye();
    auto timer = std::make_shared<asio::steady_timer>(s.io);
    const auto deadline = Clock::now() + std::chrono::seconds(2);
    auto check = std::make_shared<std::function<void()>>();
    *check = [&s, timer, deadline, check] {
      const auto open = s.open_sessions();
      if (!open.empty() && Clock::now() < deadline) {
        timer->expires_after(std::chrono::milliseconds(10));
        timer->async_wait([check](boost::system::error_code) { (*check)(); });
        return;
      }
      for (const auto& session : open) session->close_now();
      asio::post(s.io, [&s, check] {
        *check = nullptr;  // breaks the cycle of the lambda holding itself
        s.io.stop();
      });
    };
    (*check)();
  });
}

std::uint16_t Server::port() const { return impl_->acceptor.local_endpoint().port(); }

}  // namespace vemx::server
