#pragma once
// A server's shared state and request handler with no socket, and one connection's view of it: the harness
// of the request handler's tests and the memory tests.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "vemx/proto/frame.hpp"
#include "vemx/server/request_handler.hpp"

namespace vemx::test_support {

namespace fs = std::filesystem;

inline fs::path temporary_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("vemx-handler-test-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// A server's shared state and its handler, with no listener: one worker, the shipped models stored.
class Harness {
 public:
  /// `keep_dir`: the data directory outlives the harness (a restart follows); `reuse`: open the one a harness
  /// of the same name kept.
  explicit Harness(const std::string& name, const std::function<void(server::ServerConfig&, const fs::path&)>& tweak = {}, bool keep_dir = false,
                   bool reuse = false)
      : dir_(reuse ? fs::temp_directory_path() / ("vemx-handler-test-" + name + "-" + std::to_string(::getpid())) : temporary_dir(name)),
        keep_dir_(keep_dir) {
    server::ServerConfig c;
    c.data_dir = dir_ / "data";
    c.workers = 1;
    c.queue_capacity = 2;
    if (tweak) tweak(c, dir_);
    state_ = std::make_unique<server::ServerState>(c);
    handler_ = std::make_unique<server::RequestHandler>(*state_);
  }
  ~Harness() {
    handler_.reset();
    state_.reset();  // interrupts and joins the trials
    if (!keep_dir_) fs::remove_all(dir_);
  }
  server::ServerState& state() { return *state_; }
  server::RequestHandler& handler() { return *handler_; }

 private:
  fs::path dir_;
  bool keep_dir_ = false;
  std::unique_ptr<server::ServerState> state_;
  std::unique_ptr<server::RequestHandler> handler_;
};

/// One connection's state, with an outbox read back by the test.
class Peer {
 public:
  explicit Peer(server::RequestHandler& handler) : handler_(handler), state_(std::make_shared<server::Outbox>(1 << 16, [] {})) {}
  ~Peer() { handler_.close(state_); }
  server::ConnectionState& state() { return state_; }

  /// Everything the request produced (its answers, and events of this connection's subscriptions).
  std::vector<wire::Envelope> ask(const wire::Envelope& request) {
    handler_.handle(request, state_);
    return drain();
  }
  std::vector<wire::Envelope> feed(std::string_view payload) {
    handler_.handle_payload(payload, state_);
    return drain();
  }
  /// The answers alone (no TrialEvents).
  std::vector<wire::Envelope> answers(const wire::Envelope& request) {
    std::vector<wire::Envelope> out;
    for (auto& e : ask(request))
      if (!e.has_event()) out.push_back(std::move(e));
    return out;
  }
  /// The code of the request's Error, UNSPECIFIED when it was not refused.
  wire::ErrorCode code(const wire::Envelope& request) {
    const auto a = answers(request);
    return !a.empty() && a.back().has_error() ? a.back().error().code() : wire::ERROR_CODE_UNSPECIFIED;
  }
  wire::Envelope one(const wire::Envelope& request) {
    auto a = answers(request);
    EXPECT_EQ(a.size(), 1u) << request.DebugString();
    return a.empty() ? wire::Envelope() : a.back();
  }
  wire::Welcome hello(const std::string& token = "") {
    wire::Envelope e;
    e.set_request_id(1);
    e.mutable_hello()->add_versions(wire::PROTOCOL_VERSION_1);
    e.mutable_hello()->set_token(token);
    const wire::Envelope answer = one(e);
    EXPECT_TRUE(answer.has_welcome()) << answer.DebugString();
    return answer.welcome();
  }

 private:
  std::vector<wire::Envelope> drain() {
    std::vector<std::string> frames;
    std::vector<wire::Envelope> out;
    while (state_.outbox->take(frames)) {  // a file answer comes a few chunks per take
    }
    for (const auto& f : frames) {
      EXPECT_GE(f.size(), proto::kLengthPrefixBytes);
      out.push_back(proto::decode_envelope(std::string_view(f).substr(proto::kLengthPrefixBytes)));
    }
    return out;
  }

  server::RequestHandler& handler_;
  server::ConnectionState state_;
};

/// An Envelope with id `id` whose body `set` fills.
template <typename F>
wire::Envelope request(std::uint64_t id, F&& set) {
  wire::Envelope e;
  e.set_request_id(id);
  set(e);
  return e;
}

}  // namespace vemx::test_support
