// vemx-server and the C++ client in one process: the protocol's bad inputs (each with its exact error
// code, while another client keeps streaming), trials, reports, models, auth, restarts and slow subscribers.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "vemx/client/client.hpp"
#include "vemx/explorer/settings.hpp"
#include "vemx/fields/fields.hpp"
#include "vemx/memory/checkpoint.hpp"
#include "vemx/memory/models.hpp"
#include "vemx/model_store/sha256.hpp"
#include "vemx/proto/frame.hpp"
#include "vemx/server/server.hpp"
#include "vemx/server/stream_hub.hpp"

using namespace vemx;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

fs::path temporary_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("vemx-server-test-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

server::ServerConfig test_config(const fs::path& data) {
  server::ServerConfig c;
  c.listen_port = 0;
  c.data_dir = data;
  c.workers = 2;
  return c;
}
/// test_config(data) as `change` leaves it.
template <typename Change>
server::ServerConfig test_config(const fs::path& data, Change&& change) {
  server::ServerConfig c = test_config(data);
  change(c);
  return c;
}

/// A server on a free loopback port, served by a thread of its own.
class RunningServer {
 public:
  explicit RunningServer(server::ServerConfig config) : server_(std::make_unique<server::Server>(std::move(config))) {
    thread_ = std::thread([this] { server_->run(); });
  }
  ~RunningServer() { stop(); }
  void stop() {
    if (!server_) return;
    server_->stop();
    thread_.join();
    server_.reset();
  }
  std::uint16_t port() const { return server_->port(); }
  client::Endpoint endpoint() const { return {"127.0.0.1", port()}; }

 private:
  std::unique_ptr<server::Server> server_;
  std::thread thread_;
};

/// A plain blocking socket, for bytes no well-behaved client would send.
class Raw {
 public:
  explicit Raw(std::uint16_t port, int receive_buffer = 0) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (receive_buffer > 0) ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof receive_buffer);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) throw std::runtime_error("connect failed");
  }
  ~Raw() { close(); }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  void bytes(const std::string& data) { ASSERT_EQ(::send(fd_, data.data(), data.size(), MSG_NOSIGNAL), ssize_t(data.size())); }
  void send(wire::Envelope e) { bytes(proto::encode_frame(e)); }
  void shutdown_write() { ::shutdown(fd_, SHUT_WR); }
  /// The next envelope; nullopt when the peer closed (or nothing came in time).
  std::optional<wire::Envelope> read(std::chrono::milliseconds timeout = 5000ms) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      if (auto payload = decoder_.next()) return proto::decode_envelope(*payload);
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
      if (left <= 0) return std::nullopt;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, int(left)) <= 0) return std::nullopt;
      char buffer[65536];
      const ssize_t n = ::recv(fd_, buffer, sizeof buffer, 0);
      if (n <= 0) {
        peer_closed_ = true;
        return std::nullopt;
      }
      decoder_.feed(buffer, std::size_t(n));
    }
  }
  /// Reads until the peer closes; true when it did within the timeout.
  bool closed_by_peer(std::chrono::milliseconds timeout = 5000ms) {
    while (read(timeout)) {
    }
    return peer_closed_;
  }
  wire::Envelope hello(const std::string& token = "") {
    wire::Envelope e;
    e.set_request_id(1);
    e.mutable_hello()->add_versions(wire::PROTOCOL_VERSION_1);
    e.mutable_hello()->set_token(token);
    send(e);
    auto answer = read();
    if (!answer) throw std::runtime_error("no Welcome");
    return *answer;
  }

 private:
  int fd_ = -1;
  proto::FrameDecoder decoder_{1u << 30};
  bool peer_closed_ = false;
};

wire::ErrorCode error_code(const std::optional<wire::Envelope>& e) { return e && e->has_error() ? e->error().code() : wire::ERROR_CODE_UNSPECIFIED; }

template <typename F>
wire::ErrorCode refusal(F&& f) {
  try {
    f();
  } catch (const client::RemoteError& e) {
    return e.code();
  }
  return wire::ERROR_CODE_UNSPECIFIED;
}

wire::StartTrial frontier(std::uint64_t seed, double minutes) {
  wire::StartTrial s;
  s.set_world("eight_rooms");
  s.set_condition("frontier");
  s.set_seed(seed);
  s.set_minutes(minutes);
  return s;
}

/// Waits until a trial has left queued/running (bounded).
wire::TrialInfo wait_for_end(client::Client& c, const std::string& id, std::chrono::seconds timeout = 120s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    for (const auto& t : c.list_trials())
      if (t.trial_id() == id && t.state() != "queued" && t.state() != "running") return t;
    std::this_thread::sleep_for(50ms);
  }
  throw std::runtime_error("trial " + id + " did not end in time");
}

/// Waits until `done()`, 5 s at most.
template <typename Done>
void wait_up_to_5s(Done&& done) {
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (!done() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(10ms);
}

}  // namespace

// ---- bad input, while another client streams --------------------------------------------------------

class Protocol : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = temporary_dir("protocol");
    server_ = new RunningServer(test_config(dir_));
    watcher_ = client::Client::connect(server_->endpoint()).release();
    watcher_->on_event([](const wire::TrialEvent&) { ++events_; });
    // A long trial that runs through every test of the suite; the watcher streams its poses.
    long_trial_ = watcher_->start_trial(frontier(11, 600.0)).trial_id();
    watcher_->subscribe(long_trial_, {wire::POSE});
  }
  static void TearDownTestSuite() {
    delete watcher_;
    delete server_;
    fs::remove_all(dir_);
  }

  /// The watcher still receives its stream.
  static bool still_streaming() {
    const long before = events_.load();
    const auto deadline = std::chrono::steady_clock::now() + 5s;
    while (std::chrono::steady_clock::now() < deadline) {
      if (events_.load() > before + 10) return true;
      std::this_thread::sleep_for(5ms);
    }
    return false;
  }

  static inline fs::path dir_;
  static inline RunningServer* server_ = nullptr;
  static inline client::Client* watcher_ = nullptr;
  static inline std::string long_trial_;
  static inline std::atomic<long> events_{0};
};

TEST_F(Protocol, ATruncatedFrameIsAnsweredBeforeTheConnectionCloses) {
  Raw raw(server_->port());
  raw.hello();
  raw.bytes(std::string("\x00\x00\x00\x64", 4) + "0123456789");  // 100 bytes announced, 10 sent
  raw.shutdown_write();
  EXPECT_EQ(error_code(raw.read()), wire::TRUNCATED_FRAME);
  EXPECT_TRUE(raw.closed_by_peer());
  EXPECT_TRUE(still_streaming());
}

TEST_F(Protocol, ALengthPrefixOverTheLimitClosesTheConnection) {
  Raw raw(server_->port());
  raw.bytes(std::string("\x7f\xff\xff\xff", 4));
  const auto answer = raw.read();
  EXPECT_EQ(error_code(answer), wire::FRAME_TOO_LARGE);
  EXPECT_EQ(answer->request_id(), 0u);
  EXPECT_TRUE(raw.closed_by_peer());
  EXPECT_TRUE(still_streaming());
}

TEST_F(Protocol, APayloadThatIsNotAnEnvelopeIsRefusedAndTheConnectionGoesOn) {
  Raw raw(server_->port());
  raw.bytes(std::string("\x00\x00\x00\x03\xff\xff\xff", 7));
  EXPECT_EQ(error_code(raw.read()), wire::NOT_AN_ENVELOPE);
  EXPECT_TRUE(raw.hello().has_welcome()) << "the framing is intact, so the connection stays usable";
  EXPECT_TRUE(still_streaming());
}

TEST_F(Protocol, UnknownMessagesAndServerOnlyMessagesAreRefused) {
  Raw raw(server_->port());
  raw.hello();
  // request_id 5 and a field number no Envelope has (999, varint 1).
  raw.bytes(std::string("\x00\x00\x00\x05\x08\x05\xb8\x3e\x01", 9));
  auto answer = raw.read();
  EXPECT_EQ(error_code(answer), wire::UNKNOWN_MESSAGE);
  EXPECT_EQ(answer->request_id(), 5u);
  wire::Envelope welcome;
  welcome.set_request_id(6);
  welcome.mutable_welcome()->set_server_version("me");
  raw.send(welcome);
  answer = raw.read();
  EXPECT_EQ(error_code(answer), wire::UNKNOWN_MESSAGE);
  EXPECT_EQ(answer->request_id(), 6u);
  EXPECT_TRUE(still_streaming());
}

TEST_F(Protocol, AWrongProtocolVersionClosesTheConnection) {
  Raw raw(server_->port());
  wire::Envelope hello;
  hello.set_request_id(1);
  hello.mutable_hello()->add_versions(wire::ProtocolVersion(2));
  raw.send(hello);
  EXPECT_EQ(error_code(raw.read()), wire::VERSION_MISMATCH);
  EXPECT_TRUE(raw.closed_by_peer());
  EXPECT_TRUE(still_streaming());
}

TEST_F(Protocol, RequestsBeforeHelloAndASecondHelloAreRefused) {
  Raw raw(server_->port());
  wire::Envelope status;
  status.set_request_id(3);
  status.mutable_status_request();
  raw.send(status);
  EXPECT_EQ(error_code(raw.read()), wire::HELLO_REQUIRED);
  EXPECT_TRUE(raw.hello().has_welcome());
  EXPECT_EQ(error_code(raw.hello()), wire::HELLO_REQUIRED) << "one Hello per connection";
  raw.send(status);
  EXPECT_TRUE(raw.read()->has_status());
  EXPECT_TRUE(still_streaming());
}

TEST_F(Protocol, UnknownWorldsConditionsModelsAndTrialsAreRefused) {
  const auto c = client::Client::connect(server_->endpoint());
  wire::StartTrial start = frontier(1, 1.0);
  start.set_world("atlantis");
  EXPECT_EQ(refusal([&] { c->start_trial(start); }), wire::NOT_FOUND);
  start = frontier(1, 1.0);
  start.set_condition("telepathy");
  EXPECT_EQ(refusal([&] { c->start_trial(start); }), wire::INVALID_ARGUMENT);
  start = frontier(1, 1.0);
  start.set_condition("lstm-inference");
  start.set_model("no-such-model");
  EXPECT_EQ(refusal([&] { c->start_trial(start); }), wire::NOT_FOUND);
  start = frontier(1, -3.0);
  EXPECT_EQ(refusal([&] { c->start_trial(start); }), wire::INVALID_ARGUMENT);
  start = frontier(1, 1.0);
  (*start.mutable_options())["exploration.frontier.gain_scale"] = "lots";
  EXPECT_EQ(refusal([&] { c->start_trial(start); }), wire::INVALID_ARGUMENT);
  EXPECT_EQ(refusal([&] { c->get_report("t999999", false); }), wire::NOT_FOUND);
  EXPECT_EQ(refusal([&] { c->stop_trial("t999999"); }), wire::NOT_FOUND);
  EXPECT_EQ(refusal([&] { c->subscribe("t999999", {}); }), wire::NOT_FOUND);
  EXPECT_EQ(refusal([&] { c->get_report(long_trial_, false); }), wire::FAILED_PRECONDITION) << "still running: no report yet";
  EXPECT_EQ(refusal([&] { c->swap_model("baseline-convlstm", "", long_trial_); }), wire::FAILED_PRECONDITION) << "a frontier trial has no model";
  EXPECT_TRUE(still_streaming());
}

TEST_F(Protocol, UploadsWithAWrongSha256OrArchitectureAreRefusedAndTheModelsStayAsTheyWere) {
  const auto c = client::Client::connect(server_->endpoint());
  const std::string before = c->status().models(0).id();
  // Not structured bindings: the lambdas below use them, which clang 14 (the sanitizer build) cannot capture.
  const auto vae = c->download_model("baseline-vae");
  const auto lstm = c->download_model("baseline-convlstm");
  const wire::ModelInfo &vae_info = vae.first, &lstm_info = lstm.first;
  const std::string &vae_weights = vae.second, &lstm_weights = lstm.second;
  EXPECT_EQ(vae_info.architecture(), "vae");
  EXPECT_EQ(client::Client::connect(server_->endpoint())->download_model(lstm_info.id()).second, lstm_weights);

  std::string corrupt = lstm_weights;
  corrupt[corrupt.size() / 2] ^= 1;
  EXPECT_EQ(refusal([&] { c->upload_model(corrupt, lstm_info.manifest_json(), "baseline-convlstm"); }), wire::CHECKSUM_MISMATCH);
  // The VAE's weights under a ConvLSTM manifest (its id the VAE weights' own sha256).
  nlohmann::json manifest = nlohmann::json::parse(lstm_info.manifest_json());
  manifest["id"] = vae_info.id();
  EXPECT_EQ(refusal([&] { c->upload_model(vae_weights, manifest.dump(), "baseline-convlstm"); }), wire::INCOMPATIBLE_MODEL);
  EXPECT_EQ(refusal([&] { c->swap_model("baseline-vae", "baseline-convlstm", ""); }), wire::INCOMPATIBLE_MODEL);
  EXPECT_EQ(refusal([&] { c->tag_model("baseline-vae", "baseline-convlstm"); }), wire::INCOMPATIBLE_MODEL);
  for (const auto& m : c->list_models())
    if (m.architecture() == "convlstm") {
      EXPECT_EQ(m.id(), lstm_info.id()) << "nothing new stored";
    }
  EXPECT_EQ(c->status().models(0).id(), before);

  // A good upload of the same weights under a new tag, then a role swap back and forth.
  const wire::ModelInfo stored = c->upload_model(lstm_weights, lstm_info.manifest_json(), "mine");
  EXPECT_EQ(stored.id(), lstm_info.id());
  EXPECT_EQ(c->swap_model("mine", "baseline-convlstm", "").role(), "baseline-convlstm");
  EXPECT_EQ(refusal([&] { c->swap_model("mine", "no-role", ""); }), wire::INVALID_ARGUMENT);
  EXPECT_TRUE(still_streaming());
}

TEST_F(Protocol, ClientsVanishingMidUploadAndMidStreamDisturbNobody) {
  {
    Raw raw(server_->port());
    raw.hello();
    wire::Envelope begin;
    begin.set_request_id(2);
    begin.mutable_upload_model()->set_size(1000000);
    begin.mutable_upload_model()->set_sha256(std::string(64, 'a'));
    begin.mutable_upload_model()->set_manifest_json(R"({"format_version":1,"architecture":"convlstm","hyperparameters":{},"input_size":64,)"
                                                    R"("training_world":"x","steps":1,"final_ssim":0.5,"parent":"","created_utc":"","command":""})");
    raw.send(begin);
    const auto ready = raw.read();
    ASSERT_TRUE(ready) << "no answer to UploadModel";
    ASSERT_TRUE(ready->has_upload_ready()) << ready->DebugString();
    wire::Envelope chunk;
    chunk.set_request_id(3);
    chunk.mutable_upload_chunk()->set_upload_id(ready->upload_ready().upload_id());
    chunk.mutable_upload_chunk()->set_data(std::string(1000, 'x'));
    raw.send(chunk);
  }  // gone mid-upload
  const auto c = client::Client::connect(server_->endpoint());
  const std::size_t subscriptions = c->status().subscriptions();
  {
    auto streaming = client::Client::connect(server_->endpoint());
    streaming->subscribe(long_trial_, {wire::POSE, wire::MAP}, 0.2);
    EXPECT_EQ(c->status().subscriptions(), subscriptions + 1);
    std::this_thread::sleep_for(100ms);
  }  // gone mid-stream
  EXPECT_EQ(c->list_models().size(), 2u) << "no half-uploaded model";
  EXPECT_TRUE(still_streaming());
  wait_up_to_5s([&] { return c->status().subscriptions() == subscriptions; });
  EXPECT_EQ(c->status().subscriptions(), subscriptions);
}

TEST_F(Protocol, AHundredConnectionsOpenedAndDroppedAtOnce) {
  const auto c = client::Client::connect(server_->endpoint());
  const std::uint32_t connections = c->status().connections();
  {
    std::vector<std::unique_ptr<Raw>> raws;
    for (int i = 0; i < 100; ++i) {
      raws.push_back(std::make_unique<Raw>(server_->port()));
      if (i % 2 == 0) {
        wire::Envelope hello;
        hello.set_request_id(1);
        hello.mutable_hello()->add_versions(wire::PROTOCOL_VERSION_1);
        raws.back()->send(hello);
      }
    }
  }
  EXPECT_TRUE(still_streaming());
  wait_up_to_5s([&] { return c->status().connections() == connections; });
  EXPECT_EQ(c->status().connections(), connections);
}

TEST_F(Protocol, MapsArriveRateLimitedAndDecode) {
  const auto c = client::Client::connect(server_->endpoint());
  std::mutex mutex;
  std::vector<wire::TrialEvent> maps;
  std::vector<std::chrono::steady_clock::time_point> arrivals;
  c->on_event([&](const wire::TrialEvent& e) {
    std::lock_guard lock(mutex);
    if (!e.has_map()) return;
    maps.push_back(e);
    arrivals.push_back(std::chrono::steady_clock::now());
  });
  c->subscribe(long_trial_, {wire::MAP}, 0.25);
  // "MAP at most once per map_period_s of wall time": 6 maps take at least 5 periods. One period of slack:
  // two maps sent 0.25 s apart may arrive together.
  const auto count = [&] {
    std::lock_guard lock(mutex);
    return maps.size();
  };
  for (const auto deadline = std::chrono::steady_clock::now() + 20s; count() < 6 && std::chrono::steady_clock::now() < deadline;)
    std::this_thread::sleep_for(5ms);
  {
    std::lock_guard lock(mutex);
    ASSERT_GE(maps.size(), 6u) << "maps arrive";
    EXPECT_GE(std::chrono::duration<double>(arrivals[5] - arrivals[0]).count(), 4 * 0.25) << "at most one per 0.25 s";
  }
  // What the map holds depends on how far the robot got, and that on how busy the machine is: judge the
  // first map from two minutes of robot time on, when the laser has swept more than the spawn's corner.
  constexpr double judged_from_s = 120.0;
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  std::optional<wire::TrialEvent> judged;
  while (!judged && std::chrono::steady_clock::now() < deadline) {
    {
      std::lock_guard lock(mutex);
      for (const auto& e : maps)
        if (e.t_s() >= judged_from_s) {
          judged = e;
          break;
        }
    }
    if (!judged) std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(judged) << "no map from " << judged_from_s << " s of robot time within 20 s";
  const auto& m = judged->map();
  const auto cells = proto::decode_cells_rle(m.cells_rle(), std::size_t(m.width()) * m.height());
  EXPECT_EQ(m.resolution_m(), 0.05);
  EXPECT_GT(std::count(cells.begin(), cells.end(), std::int8_t(0)), 1000) << "free space around the robot";
  EXPECT_GT(std::count(cells.begin(), cells.end(), std::int8_t(100)), 100) << "walls at t = " << judged->t_s() << " s";
}

// ---- trials, reports, restarts -----------------------------------------------------------------------

TEST(Trials, RunStreamReportAndCancel) {
  const fs::path dir = temporary_dir("trials");
  {
    auto config = test_config(dir);
    config.workers = 1;
    RunningServer server(config);
    const auto c = client::Client::connect(server.endpoint());
    std::mutex mutex;
    std::vector<wire::TrialEvent> events;
    c->on_event([&](const wire::TrialEvent& e) {
      std::lock_guard lock(mutex);
      events.push_back(e);
    });
    c->subscribe("", {wire::EVENTS});
    const std::string id = c->start_trial(frontier(3, 2.0)).trial_id();
    const auto queued = c->start_trial(frontier(4, 2.0));
    EXPECT_EQ(queued.queue_position(), 1u) << "one worker, busy";
    EXPECT_EQ(c->stop_trial(queued.trial_id()).state(), "cancelled");
    const wire::TrialInfo done = wait_for_end(*c, id);
    EXPECT_EQ(done.state(), "finished");
    EXPECT_EQ(done.end_reason(), "time_limit");
    EXPECT_EQ(refusal([&] { c->stop_trial(id); }), wire::FAILED_PRECONDITION) << "it has ended";
    // The finished trial's End may still be on its way: wait for it, then the ends must be exactly these.
    const auto ends = [&] {
      std::lock_guard lock(mutex);
      std::vector<std::string> out;
      for (const auto& e : events)
        if (e.has_end()) out.push_back(e.trial_id() + " " + e.end().state());
      return out;
    };
    for (const auto deadline = std::chrono::steady_clock::now() + 10s; ends().size() < 2 && std::chrono::steady_clock::now() < deadline;)
      std::this_thread::sleep_for(5ms);
    EXPECT_EQ(ends(), (std::vector<std::string>{queued.trial_id() + " cancelled", id + " finished"}));
  }
  fs::remove_all(dir);
}

TEST(Trials, StopEndsARunningTrialAndItsReportSaysSo) {
  const fs::path dir = temporary_dir("stop");
  {
    RunningServer server(test_config(dir));
    const auto c = client::Client::connect(server.endpoint());
    std::atomic<bool> ended{false};
    std::string end_state;
    c->on_event([&](const wire::TrialEvent& e) {
      if (e.has_end()) {
        end_state = e.end().state();
        ended = true;
      }
    });
    const std::string id = c->start_trial(frontier(5, 600.0)).trial_id();
    c->subscribe(id, {wire::EVENTS});
    std::this_thread::sleep_for(300ms);
    EXPECT_EQ(c->stop_trial(id).state(), "running");
    const auto deadline = std::chrono::steady_clock::now() + 30s;
    while (!ended && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(10ms);
    ASSERT_TRUE(ended);
    EXPECT_EQ(end_state, "stopped");
    // The end event comes after the report is stored: it can be fetched at once.
    const client::ReportFiles report = c->get_report(id, true);
    EXPECT_EQ(report.header.trial().state(), "stopped");
    const auto json = nlohmann::json::parse(report.files.at("report.json"));
    EXPECT_EQ(json["summary"]["end_reason"], "stopped");
    EXPECT_EQ(report.header.report_json(), report.files.at("report.json"));
    EXPECT_EQ(report.files.at("map.png").substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    EXPECT_NEAR(report.header.sim_time_s(), json["summary"]["sim_time_s"].get<double>(), 1e-9);
  }
  fs::remove_all(dir);
}

TEST(Trials, ATrialAnsweredWithQueuePositionZeroAndStoppedAtOnceEndsStoppedWithItsReport) {
  // PROTOCOL.md §5.2: queue_position 0 means a worker took the trial at once, so it is running when the answer
  // arrives, and §5.3: StopTrial of a running trial ends it as `stopped`, with its report. Back to back, with
  // the one worker just freed by the trial before, forty times.
  const fs::path dir = temporary_dir("start-stop");
  {
    server::ServerConfig config = test_config(dir);
    config.workers = 1;
    RunningServer server(config);
    const auto c = client::Client::connect(server.endpoint());
    for (int i = 0; i < 40; ++i) {
      const wire::TrialStarted started = c->start_trial(frontier(std::uint64_t(i), 600.0));
      ASSERT_EQ(started.queue_position(), 0u) << "try " << i << ": the worker is idle";
      EXPECT_EQ(c->stop_trial(started.trial_id()).state(), "running") << "try " << i;
      const wire::TrialInfo ended = wait_for_end(*c, started.trial_id());
      ASSERT_EQ(ended.state(), "stopped") << "try " << i;
      const client::ReportFiles report = c->get_report(started.trial_id(), false);
      EXPECT_EQ(nlohmann::json::parse(report.header.report_json())["summary"]["end_reason"], "stopped") << "try " << i;
    }
  }
  fs::remove_all(dir);
}

TEST(Trials, ARestartKeepsReportsAndModelsAndMarksInterruptedTrials) {
  const fs::path dir = temporary_dir("restart");
  std::string finished, interrupted, stored_report;
  {
    RunningServer server(test_config(dir));
    const auto c = client::Client::connect(server.endpoint());
    finished = c->start_trial(frontier(6, 1.0)).trial_id();
    wait_for_end(*c, finished);
    stored_report = c->get_report(finished, true).files.at("report.json");
    const auto [info, weights] = c->download_model("baseline-convlstm");
    c->tag_model(info.id(), "kept");
    interrupted = c->start_trial(frontier(7, 600.0)).trial_id();
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (std::chrono::steady_clock::now() < deadline) {
      const auto list = c->list_trials();
      if (std::any_of(list.begin(), list.end(), [&](const auto& t) { return t.trial_id() == interrupted && t.sim_time_s() > 1.0; })) break;
      std::this_thread::sleep_for(20ms);
    }
    std::atomic<bool> told_interrupted{false};
    c->on_event([&](const wire::TrialEvent& e) {
      if (e.has_end() && e.trial_id() == interrupted && e.end().state() == "interrupted") told_interrupted = true;
    });
    c->subscribe(interrupted, {wire::EVENTS});
    server.stop();  // as SIGINT/SIGTERM do
    EXPECT_TRUE(told_interrupted) << "connections get the end events before they close";
    EXPECT_THROW(c->status(), client::ConnectionError) << "told SHUTTING_DOWN, then closed";
    EXPECT_FALSE(c->connected());
  }
  {
    RunningServer server(test_config(dir));
    const auto c = client::Client::connect(server.endpoint());
    EXPECT_EQ(c->get_report(finished, true).files.at("report.json"), stored_report);
    const auto partial = c->get_report(interrupted, true);
    EXPECT_EQ(partial.header.trial().state(), "interrupted");
    EXPECT_EQ(nlohmann::json::parse(partial.files.at("report.json"))["summary"]["end_reason"], "interrupted");
    EXPECT_GT(partial.header.sim_time_s(), 1.0);
    bool kept = false;
    for (const auto& m : c->list_models())
      for (const auto& t : m.tags()) kept |= t == "kept";
    EXPECT_TRUE(kept);
    EXPECT_EQ(c->list_trials().size(), 2u);
  }
  fs::remove_all(dir);
}

TEST(Trials, AHotSwapDuringARunningTrialShowsInItsReport) {
  const fs::path dir = temporary_dir("swap");
  {
    RunningServer server(test_config(dir));
    const auto c = client::Client::connect(server.endpoint());
    // A second ConvLSTM of the shipped architecture with other weights.
    const auto [baseline, baseline_weights] = c->download_model("baseline-convlstm");
    nlohmann::json manifest = nlohmann::json::parse(baseline.manifest_json());
    const std::vector<char> other = memory::ConvLstmAutoencoder(memory::convlstm_config_from_json(manifest["hyperparameters"]), 5).save_weights();
    manifest["id"] = model_store::sha256_hex(other.data(), other.size());
    const wire::ModelInfo uploaded = c->upload_model(std::string(other.begin(), other.end()), manifest.dump(), "other");

    std::mutex mutex;
    std::vector<wire::TrialEvent> events;
    c->on_event([&](const wire::TrialEvent& e) {
      std::lock_guard lock(mutex);
      if (!e.has_pose()) events.push_back(e);
    });
    c->subscribe("", {wire::SSIM, wire::EVENTS, wire::FRAMES});
    wire::StartTrial start = frontier(12, 1.5);
    start.set_condition("lstm-inference");
    (*start.mutable_options())["memory.score_every_ticks"] = "5";
    const std::string id = c->start_trial(start).trial_id();
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (std::chrono::steady_clock::now() < deadline) {
      const auto list = c->list_trials();
      if (std::any_of(list.begin(), list.end(), [&](const auto& t) { return t.trial_id() == id && t.sim_time_s() > 20.0; })) break;
      std::this_thread::sleep_for(20ms);
    }
    EXPECT_EQ(refusal([&] { c->swap_model("baseline-vae", "", id); }), wire::INCOMPATIBLE_MODEL);
    EXPECT_EQ(c->swap_model("other", "", id).model_id(), uploaded.id());
    EXPECT_EQ(wait_for_end(*c, id).state(), "finished");
    EXPECT_EQ(refusal([&] { c->swap_model("other", "", id); }), wire::FAILED_PRECONDITION) << "it has ended";

    const auto report = nlohmann::json::parse(c->get_report(id, true).files.at("report.json"));
    EXPECT_EQ(report["summary"]["model_id"], baseline.id());
    ASSERT_EQ(report["model_swaps"].size(), 1u);
    EXPECT_EQ(report["model_swaps"][0]["model_id"], uploaded.id());
    EXPECT_GT(report["model_swaps"][0]["t_s"].get<double>(), 20.0);
    // §6.4: a trial's End comes after its other events; wait for it, then count them.
    const auto has_end = [&] {
      std::lock_guard lock(mutex);
      return std::any_of(events.begin(), events.end(), [&](const auto& e) { return e.trial_id() == id && e.has_end(); });
    };
    for (const auto end_deadline = std::chrono::steady_clock::now() + 10s; !has_end() && std::chrono::steady_clock::now() < end_deadline;)
      std::this_thread::sleep_for(5ms);
    ASSERT_TRUE(has_end());
    std::lock_guard lock(mutex);
    int ssim = 0, frames = 0, swaps = 0;
    for (const auto& e : events) {
      if (e.trial_id() != id) continue;
      if (e.has_ssim()) {
        ++ssim;
        EXPECT_EQ(e.ssim().frame_ssim_size(), 10);
      }
      if (e.has_frames()) {
        ++frames;
        EXPECT_EQ(e.frames().frame().size(), 64u * 64u);
        EXPECT_EQ(e.frames().reconstruction().size(), 64u * 64u);
      }
      if (e.has_model_swap()) {
        ++swaps;
        EXPECT_EQ(e.model_swap().model_id(), uploaded.id());
      }
    }
    EXPECT_EQ(ssim, 179) << "every 5th tick of 900, once the first clip of 10 frames is full";
    EXPECT_EQ(frames, ssim);
    EXPECT_EQ(swaps, 1);
  }
  {
    // A swap asked for the moment a trial is started is not lost, whether it was still queued or not.
    RunningServer server(test_config(dir));
    const auto c = client::Client::connect(server.endpoint());
    wire::StartTrial start = frontier(13, 0.2);
    start.set_condition("lstm-inference");
    (*start.mutable_options())["memory.score_every_ticks"] = "5";
    const std::string id = c->start_trial(start).trial_id();
    c->swap_model("other", "", id);
    wait_for_end(*c, id);
    const auto report = nlohmann::json::parse(c->get_report(id, true).files.at("report.json"));
    const std::string other_id = c->download_model("other").first.id();
    const bool at_start = report["summary"]["model_id"] == other_id && report["model_swaps"].empty();
    const bool swapped = report["model_swaps"].size() == 1 && report["model_swaps"][0]["model_id"] == other_id;
    EXPECT_TRUE(at_start || swapped) << report["summary"]["model_id"] << " " << report["model_swaps"];
  }
  fs::remove_all(dir);
}

TEST(Streams, ASlowSubscriberLosesItsOldestTelemetryWithoutSlowingTheTrial) {
  const fs::path dir = temporary_dir("slow");
  {
    RunningServer server(test_config(dir, [](server::ServerConfig& c) { c.subscriber_queue = 8; }));
    Raw slow(server.port(), 2048);  // a tiny receive window, and it does not read
    slow.hello();
    wire::Envelope sub;
    sub.set_request_id(2);
    sub.mutable_subscribe()->add_streams(wire::POSE);
    sub.mutable_subscribe()->add_streams(wire::EVENTS);
    slow.send(sub);
    const auto c = client::Client::connect(server.endpoint());
    const std::string id = c->start_trial(frontier(8, 6.0)).trial_id();
    // Not slowed: the trial ends while its subscriber has read nothing (a trial that waited for it would
    // never end). How fast it ends is the benchmarks' business (about 3 s here, several times that under the
    // sanitizers).
    EXPECT_EQ(wait_for_end(*c, id, 300s).state(), "finished");
    std::uint64_t dropped = 0;
    bool end = false;
    std::uint32_t last_tick = 0;
    bool ordered = true;
    std::size_t received = 0;
    while (auto e = slow.read(2000ms)) {
      if (!e->has_event()) continue;
      ++received;
      ordered &= e->event().tick() >= last_tick;
      last_tick = e->event().tick();
      dropped = std::max(dropped, e->event().dropped());
      end |= e->event().has_end();
    }
    EXPECT_TRUE(end) << "the newest message (the end) is never the one dropped";
    EXPECT_TRUE(ordered) << "what arrives arrives in order";
    // Whether this one dropped depends on how much the kernel's socket buffers absorbed; the exact drop
    // accounting is StreamHub.AFullOutboxDropsTheOldestAndCountsIt's.
    std::printf("slow subscriber: %zu events received, %llu dropped\n", received, static_cast<unsigned long long>(dropped));
  }
  fs::remove_all(dir);
}

namespace {

/// A file of `size` bytes (byte i is i % 251) that fails to read past `fail_at`.
class PatternFile final : public server::FileSource {
 public:
  PatternFile(std::uint64_t size, std::uint64_t fail_at = ~0ull) : size_(size), fail_at_(fail_at) {}
  std::uint64_t size() const override { return size_; }
  std::string read(std::uint64_t offset, std::size_t n) override {
    if (offset + n > fail_at_) throw std::runtime_error("the disk is gone");
    std::string bytes(n, '\0');
    for (std::size_t i = 0; i < n; ++i) bytes[i] = char((offset + i) % 251);
    return bytes;
  }

 private:
  std::uint64_t size_, fail_at_;
};

std::vector<wire::Envelope> decoded(const std::vector<std::string>& frames) {
  std::vector<wire::Envelope> out;
  for (const auto& f : frames) out.push_back(proto::decode_envelope(std::string_view(f).substr(4)));
  return out;
}

}  // namespace

TEST(Outbox, AFileIsFramedAsTheWriterTakesItInResponseOrderAndAFailedReadEndsItsAnswer) {
  server::Outbox box(16, [] {});
  box.push_response(proto::encode_frame([] {
    wire::Envelope e;
    e.set_request_id(1);
    e.mutable_model_header()->set_size(10u << 20);
    return e;
  }()));
  const std::size_t header_bytes = std::size_t(box.outstanding_response_bytes());
  box.push_file(1, "m.pt", std::make_shared<PatternFile>(10u << 20), 1u << 20, 16u << 20, "download_model");
  box.push_response(proto::encode_frame([] {
    wire::Envelope e;
    e.set_request_id(2);
    e.mutable_status();
    return e;
  }()));
  const std::uint64_t all = box.outstanding_response_bytes();
  EXPECT_GT(all, header_bytes + (10u << 20)) << "the file counts whole while it waits, and the Status behind it";
  box.push_telemetry(proto::encode_frame([] {
                       wire::Envelope e;
                       e.set_request_id(9);
                       e.mutable_event()->set_trial_id("t");
                       return e;
                     }()),
                     nullptr);
  // "FileChunks ... at most chunk_bytes each": a take frames at most kFileBytesPerTake (4 MiB) of the file,
  // and what is behind the file (request 2's answer) waits for it: answers come in request order.
  std::vector<std::string> frames;
  ASSERT_TRUE(box.take(frames));
  auto first = decoded(frames);
  ASSERT_EQ(first.size(), 1u + 4u + 1u) << "header, 4 chunks, then the event (events may come between chunks)";
  EXPECT_TRUE(first[0].has_model_header());
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(first[1 + i].request_id(), 1u);
    EXPECT_EQ(first[1 + i].file_chunk().offset(), std::uint64_t(i) << 20);
    EXPECT_EQ(first[1 + i].file_chunk().data(), PatternFile(10u << 20).read(std::uint64_t(i) << 20, 1u << 20));
    EXPECT_FALSE(first[1 + i].file_chunk().last());
  }
  EXPECT_TRUE(first[5].has_event());
  EXPECT_EQ(box.outstanding_response_bytes(), all - header_bytes - (4u << 20));
  frames.clear();
  ASSERT_TRUE(box.take(frames));
  EXPECT_EQ(decoded(frames).size(), 4u);
  frames.clear();
  ASSERT_TRUE(box.take(frames));
  const auto last = decoded(frames);
  ASSERT_EQ(last.size(), 3u) << "the file's last 2 MiB, then request 2's answer";
  EXPECT_EQ(last[1].file_chunk().offset(), 9u << 20);
  EXPECT_TRUE(last[1].file_chunk().last());
  EXPECT_TRUE(last[2].has_status());
  EXPECT_EQ(box.outstanding_response_bytes(), 0u);
  frames.clear();
  EXPECT_FALSE(box.take(frames));

  // "An empty file is one chunk with no data and last set."
  box.push_file(3, "empty", std::make_shared<PatternFile>(0), 1u << 20, 16u << 20, "get_report");
  ASSERT_TRUE(box.take(frames));
  const auto empty = decoded(frames);
  ASSERT_EQ(empty.size(), 1u);
  EXPECT_TRUE(empty[0].file_chunk().last());
  EXPECT_TRUE(empty[0].file_chunk().data().empty());

  // A read that fails midway: the chunks before it, then an INTERNAL Error, the last message for its id.
  frames.clear();
  box.push_file(4, "m.pt", std::make_shared<PatternFile>(3u << 20, 2u << 20), 1u << 20, 16u << 20, "download_model");
  ASSERT_TRUE(box.take(frames));
  const auto failed = decoded(frames);
  ASSERT_EQ(failed.size(), 3u);
  EXPECT_EQ(failed[1].file_chunk().offset(), 1u << 20);
  EXPECT_EQ(failed[2].request_id(), 4u);
  EXPECT_EQ(failed[2].error().code(), wire::INTERNAL);
  EXPECT_EQ(failed[2].error().message(), "download_model: m.pt could not be read to its end: the disk is gone");
  EXPECT_EQ(box.outstanding_response_bytes(), 0u);
}

TEST(StreamHub, AFullOutboxDropsTheOldestAndCountsIt) {
  std::atomic<int> wakes{0};
  auto outbox = std::make_shared<server::Outbox>(8, [&] { ++wakes; });
  server::StreamHub hub;
  const std::uint64_t id = hub.reserve_id();
  hub.subscribe(id, outbox, 42, "t000001", server::stream_bit(wire::POSE) | server::stream_bit(wire::MAP), 10.0);
  std::vector<std::string> frames;
  EXPECT_FALSE(outbox->take(frames)) << "empty: the writer now waits";
  for (int i = 1; i <= 100; ++i) {
    wire::TrialEvent e;
    e.set_tick(std::uint32_t(i));
    e.mutable_pose()->set_x(i);
    hub.publish("t000001", wire::POSE, e);
    hub.publish("t000002", wire::POSE, e);  // another trial: not subscribed
    hub.publish("t000001", wire::SSIM, e);  // another stream: not subscribed
  }
  EXPECT_EQ(wakes.load(), 1) << "one wake for the waiting writer, not one per frame";
  outbox->push_response(proto::encode_frame(wire::Envelope()));
  ASSERT_TRUE(outbox->take(frames));
  ASSERT_EQ(frames.size(), 9u) << "the response and the 8 newest events";
  EXPECT_EQ(frames[0].size(), 4u) << "responses first";
  for (std::size_t k = 1; k < frames.size(); ++k) {
    const wire::Envelope e = proto::decode_envelope(frames[k].substr(4));
    EXPECT_EQ(e.request_id(), 42u);
    EXPECT_EQ(e.event().trial_id(), "t000001");
    EXPECT_EQ(e.event().tick(), 92u + k);
    // §6.2 "dropped: how many events of this subscription had been dropped when this one was written to the
    // connection"; §6.4 "a gap: dropped in the next event that arrives is larger than in the previous one, by
    // the number lost": the first event after the gap says 92 (ticks 1-92 lost), and so do the rest of the batch.
    EXPECT_EQ(e.event().dropped(), 92u);
  }
  EXPECT_EQ(hub.dropped_total(), 92u);
  // A second gap, then the trial's End: 10 more events into the 8 places (101 and 102 dropped), then the End
  // (never dropped) pushes out 103. The client saw tick 100 with 92; the next it sees is 104 with 95: 3 lost.
  for (int i = 101; i <= 110; ++i) {
    wire::TrialEvent e;
    e.set_tick(std::uint32_t(i));
    hub.publish("t000001", wire::POSE, e);
  }
  wire::TrialEvent end;
  end.set_tick(110);
  end.mutable_end()->set_reason("time_limit");
  hub.publish("t000001", wire::EVENTS, end);  // not subscribed to EVENTS: nothing
  hub.subscribe(hub.reserve_id(), outbox, 43, "t000001", server::stream_bit(wire::EVENTS), 10.0);
  hub.publish("t000001", wire::EVENTS, end);
  frames.clear();
  ASSERT_TRUE(outbox->take(frames));
  ASSERT_EQ(frames.size(), 8u) << "ticks 104-110 and the End";
  for (std::size_t k = 0; k + 1 < frames.size(); ++k) {
    const wire::Envelope e = proto::decode_envelope(frames[k].substr(4));
    EXPECT_EQ(e.event().tick(), 104u + k);
    EXPECT_EQ(e.event().dropped(), 95u) << "the count rose by the 3 lost since tick 100";
  }
  const wire::Envelope last = proto::decode_envelope(frames.back().substr(4));
  ASSERT_TRUE(last.event().has_end());
  EXPECT_EQ(last.request_id(), 43u);
  EXPECT_EQ(last.event().dropped(), 0u) << "the End's subscription (43) lost nothing; the count is per subscription";
  EXPECT_EQ(hub.dropped_total(), 95u);
  // MAP: at most once per period, and wants() says whether a map is due.
  EXPECT_TRUE(hub.wants("t000001", wire::MAP));
  hub.publish("t000001", wire::MAP, wire::TrialEvent());
  EXPECT_FALSE(hub.wants("t000001", wire::MAP)) << "the next map is due in 10 s";
  EXPECT_FALSE(hub.wants("t000001", wire::SSIM));
  EXPECT_FALSE(hub.unsubscribe(id, nullptr)) << "only its connection may end it";
  EXPECT_TRUE(hub.unsubscribe(id, outbox.get()));
  EXPECT_FALSE(hub.wants("t000001", wire::POSE));
}

// ---- connection limits (PROTOCOL.md §10) ----------------------------------------------------------------

TEST(Limits, ConnectionsBeyondTheLimitsAreClosedAtOnceAndASilentOneIsClosedAfterTheHelloTimeout) {
  const fs::path dir = temporary_dir("limits");
  {
    auto config = test_config(dir);
    config.max_connections = 4;
    config.max_connections_before_hello = 2;
    config.hello_timeout_s = 0.5;
    RunningServer server(config);
    // "max_connections_before_hello": two connections that have not said Hello hold the places before Hello
    auto silent1 = std::make_unique<Raw>(server.port()), silent2 = std::make_unique<Raw>(server.port());
    std::this_thread::sleep_for(100ms);  // both accepted
    Raw third(server.port());
    EXPECT_TRUE(third.closed_by_peer(2000ms)) << "a third before Hello is closed at once";
    // "hello_timeout_s": without Hello this long, HELLO_REQUIRED (request id 0) and the connection closes
    const auto start = std::chrono::steady_clock::now();
    const auto error = silent1->read(3000ms);
    ASSERT_TRUE(error.has_value());
    EXPECT_EQ(error->error().code(), wire::HELLO_REQUIRED);
    EXPECT_EQ(error->request_id(), 0u);
    EXPECT_EQ(error->error().message(), "hello: none within 0.5 s; the connection is closed");
    EXPECT_TRUE(silent1->closed_by_peer(2000ms));
    EXPECT_TRUE(silent2->closed_by_peer(2000ms));
    EXPECT_LT(std::chrono::steady_clock::now() - start, 2s);
    silent1.reset();
    silent2.reset();
    std::this_thread::sleep_for(100ms);  // their places are free again
    // "max_connections": four that said Hello stand (the timeout does not touch them); a fifth is closed at once
    std::vector<std::unique_ptr<Raw>> open;
    for (int i = 0; i < 4; ++i) {
      open.push_back(std::make_unique<Raw>(server.port()));
      EXPECT_TRUE(open.back()->hello().has_welcome()) << i;
    }
    Raw fifth(server.port());
    EXPECT_TRUE(fifth.closed_by_peer(2000ms));
    std::this_thread::sleep_for(700ms);  // past the Hello timeout
    wire::Envelope status;
    status.set_request_id(5);
    status.mutable_status_request();
    open[0]->send(status);
    const auto answer = open[0]->read();
    ASSERT_TRUE(answer.has_value());
    EXPECT_TRUE(answer->has_status()) << "a connection that said Hello is not timed out";
    open.pop_back();
    std::this_thread::sleep_for(100ms);
    Raw again(server.port());
    EXPECT_TRUE(again.hello().has_welcome()) << "a place freed is taken again";
  }
  fs::remove_all(dir);
}

TEST(Limits, AConnectionSilentBothWaysForTheIdleTimeoutIsClosed) {
  const fs::path dir = temporary_dir("idle");
  {
    RunningServer server(test_config(dir, [](server::ServerConfig& c) { c.idle_timeout_s = 1; }));
    Raw idle(server.port()), busy(server.port());
    ASSERT_TRUE(idle.hello().has_welcome());
    ASSERT_TRUE(busy.hello().has_welcome());
    const auto start = std::chrono::steady_clock::now();
    // "idle_timeout_s: a connection with no byte in either direction this long is closed (IDLE_TIMEOUT)"
    for (int i = 0; i < 4; ++i) {  // 2 s of a request every 0.5 s: never idle for 1 s
      std::this_thread::sleep_for(500ms);
      wire::Envelope status;
      status.set_request_id(10 + i);
      status.mutable_status_request();
      busy.send(status);
      const auto answer = busy.read();
      ASSERT_TRUE(answer.has_value() && answer->has_status()) << i;
    }
    const auto error = idle.read(100ms);
    ASSERT_TRUE(error.has_value()) << "closed after 1 s, with its reason";
    EXPECT_EQ(error->request_id(), 0u);
    EXPECT_EQ(error->error().code(), wire::IDLE_TIMEOUT);
    EXPECT_EQ(error->error().message(), "idle: nothing either way for 1 s; the connection is closed");
    EXPECT_TRUE(idle.closed_by_peer(1000ms));
    EXPECT_GE(std::chrono::steady_clock::now() - start, 1s);
  }
  fs::remove_all(dir);
}

int open_files() {
  int n = 0;
  for ([[maybe_unused]] const auto& f : fs::directory_iterator("/proc/self/fd")) ++n;
  return n;
}

long rss_kib() {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

TEST(Limits, PipelinedDownloadsNeverReadHoldTheBoundNotTheirSumAndAllArriveWhenRead) {
  const fs::path dir = temporary_dir("outstanding");
  {
    RunningServer server(test_config(dir, [](server::ServerConfig& c) { c.max_outstanding_answer_bytes = 1u << 20; }));
    const auto healthy = client::Client::connect(server.endpoint());
    const auto [info, weights] = healthy->download_model("baseline-vae");
    ASSERT_GT(weights.size(), 10u << 20);
    // 20 DownloadModels of the 15 MB VAE and a Status pipelined on a connection that reads nothing for a while.
    Raw greedy(server.port(), 64 * 1024);
    ASSERT_TRUE(greedy.hello().has_welcome());
    std::string pipelined;
    for (int i = 0; i < 20; ++i) {
      wire::Envelope d;
      d.set_request_id(100 + i);
      d.mutable_download_model()->set_model("baseline-vae");
      pipelined += proto::encode_frame(d);
    }
    wire::Envelope status;
    status.set_request_id(200);
    status.mutable_status_request();
    pipelined += proto::encode_frame(status);
    const long rss_before = rss_kib();
    const int files_before = open_files();
    greedy.bytes(pipelined);
    std::this_thread::sleep_for(500ms);
    const long held_mib = (rss_kib() - rss_before) / 1024;
    // Each download being answered holds its file open: with reading stopped at the bound, a few, not 20.
    EXPECT_LE(open_files() - files_before, 3) << "downloads taken in while the connection owes more than the bound";
    const auto start = std::chrono::steady_clock::now();
    EXPECT_NO_THROW(healthy->status()) << "another client is not disturbed";
    EXPECT_LT(std::chrono::steady_clock::now() - start, 1s);
    // "max_outstanding_answer_bytes": the greedy connection holds about one model, not twenty (300 MB).
    EXPECT_LT(held_mib, 100) << "RSS grew by " << held_mib << " MiB";
    // Read now: every download whole, in request order, then the Status.
    std::uint64_t expected_id = 100;
    std::string file;
    for (;;) {
      const auto m = greedy.read(10000ms);
      ASSERT_TRUE(m.has_value()) << "stopped at request " << expected_id;
      if (m->has_status()) {
        EXPECT_EQ(m->request_id(), 200u);
        EXPECT_EQ(expected_id, 120u) << "the Status after every download";
        break;
      }
      ASSERT_EQ(m->request_id(), expected_id);
      if (m->has_model_header()) {
        EXPECT_EQ(m->model_header().size(), weights.size());
        file.clear();
        continue;
      }
      ASSERT_TRUE(m->has_file_chunk()) << m->DebugString().substr(0, 200);
      EXPECT_EQ(m->file_chunk().offset(), file.size());
      file += m->file_chunk().data();
      if (m->file_chunk().last()) {
        EXPECT_EQ(file, weights) << "download " << expected_id;
        ++expected_id;
      }
    }
  }
  fs::remove_all(dir);
}

TEST(Limits, AnUploadIsSpooledToDiskUnderTheDataDirectoryAndItsFileGoesWithIt) {
  const fs::path dir = temporary_dir("spool");
  fs::create_directories(dir / "uploads");
  std::ofstream(dir / "uploads" / "7.part") << "left by a crash";
  {
    RunningServer server(test_config(dir));
    EXPECT_FALSE(fs::exists(dir / "uploads" / "7.part")) << "a crash's spool files are removed at start-up";
    auto spooled = [&] {
      std::vector<std::uintmax_t> sizes;
      for (const auto& f : fs::directory_iterator(dir / "uploads")) sizes.push_back(fs::file_size(f.path()));
      return sizes;
    };
    const auto c = client::Client::connect(server.endpoint());
    const auto [info, weights] = c->download_model("baseline-vae");
    {
      Raw raw(server.port());
      raw.hello();
      wire::Envelope begin;
      begin.set_request_id(2);
      begin.mutable_upload_model()->set_size(weights.size());
      begin.mutable_upload_model()->set_sha256(model_store::sha256_hex(weights.data(), weights.size()));
      begin.mutable_upload_model()->set_manifest_json(info.manifest_json());
      begin.mutable_upload_model()->set_tag("spooled");
      raw.send(begin);
      const auto ready = raw.read();
      ASSERT_TRUE(ready && ready->has_upload_ready());
      wire::Envelope chunk;
      chunk.set_request_id(3);
      chunk.mutable_upload_chunk()->set_upload_id(ready->upload_ready().upload_id());
      chunk.mutable_upload_chunk()->set_data(weights.substr(0, 100000));
      raw.send(chunk);
      EXPECT_EQ(c->status().server_version(), "0.1.0");  // the chunk is handled by now (one connection at a time, in order)
      std::vector<std::uintmax_t> sizes;
      for (int i = 0; i < 100 && (sizes = spooled()) != std::vector<std::uintmax_t>{100000}; ++i) std::this_thread::sleep_for(10ms);
      EXPECT_EQ(sizes, std::vector<std::uintmax_t>{100000}) << "the bytes received so far, on disk";
    }  // gone mid-upload
    std::vector<std::uintmax_t> left{1};
    for (int i = 0; i < 200 && !(left = spooled()).empty(); ++i) std::this_thread::sleep_for(10ms);
    EXPECT_TRUE(left.empty()) << "its spool file goes with the connection";
    // A whole upload: stored, byte for byte, and nothing stays in the spool.
    const wire::ModelInfo stored = c->upload_model(weights, info.manifest_json(), "spooled");
    EXPECT_EQ(stored.id(), info.id());
    EXPECT_TRUE(spooled().empty());
    EXPECT_EQ(c->download_model("spooled").second, weights);
  }
  fs::remove_all(dir);
}

TEST(Limits, FramesBeforeHelloAreSmallAndAFrameOfExactlyMaxFrameBytesIsTaken) {
  const fs::path dir = temporary_dir("frame-limits");
  {
    RunningServer server(test_config(dir));
    // "frames before Hello: 64 KiB ... a longer length prefix ... is FRAME_TOO_LARGE and closes it"
    Raw big(server.port());
    big.bytes(std::string("\x00\x01\x00\x01", 4));  // 65537
    const auto refused = big.read();
    ASSERT_TRUE(refused.has_value());
    EXPECT_EQ(refused->error().code(), wire::FRAME_TOO_LARGE);
    EXPECT_EQ(refused->error().message(), "frame: a length prefix of 65537 bytes, the limit is 65536 before Hello");
    EXPECT_TRUE(big.closed_by_peer());
    Raw exact(server.port());
    exact.bytes(std::string("\x00\x01\x00\x00", 4) + std::string(65536, '\xff'));  // 65536: taken (and not an Envelope)
    const auto junk = exact.read();
    ASSERT_TRUE(junk.has_value());
    EXPECT_EQ(junk->error().code(), wire::NOT_AN_ENVELOPE) << "the connection stays open";
    EXPECT_TRUE(exact.hello().has_welcome());
    // After Hello the limit is max_frame_bytes (16 MiB): a request of exactly that size is taken and answered.
    wire::Envelope stop;
    stop.set_request_id(7);
    std::size_t id_bytes = (16u << 20) - 13;
    stop.mutable_stop_trial()->set_trial_id(std::string(id_bytes, 'x'));
    while (stop.ByteSizeLong() > (16u << 20)) stop.mutable_stop_trial()->set_trial_id(std::string(--id_bytes, 'x'));
    ASSERT_EQ(stop.ByteSizeLong(), std::size_t(16u << 20));
    exact.send(stop);
    const auto answer = exact.read(10000ms);
    ASSERT_TRUE(answer.has_value());
    EXPECT_EQ(answer->request_id(), 7u);
    EXPECT_EQ(answer->error().code(), wire::NOT_FOUND) << "a frame of exactly max_frame_bytes is a request like any other";
  }
  fs::remove_all(dir);
}

// ---- auth and start-up ---------------------------------------------------------------------------------

TEST(Auth, MutatingOperationsNeedTheTokenAndReadsOnlyWhenConfigured) {
  const fs::path dir = temporary_dir("auth");
  std::ofstream(dir / "token") << "s3cret\n";
  fs::permissions(dir / "token", fs::perms::owner_read | fs::perms::owner_write);  // a secret is private (§4)
  {
    auto config = test_config(dir / "data");
    config.token_file = dir / "token";
    RunningServer server(config);
    const auto anonymous = client::Client::connect(server.endpoint());
    EXPECT_FALSE(anonymous->welcome().authenticated());
    EXPECT_NO_THROW(anonymous->status());
    EXPECT_EQ(refusal([&] { anonymous->start_trial(frontier(1, 0.1)); }), wire::UNAUTHENTICATED);
    EXPECT_EQ(refusal([&] { anonymous->tag_model("baseline-vae", "x"); }), wire::UNAUTHENTICATED);
    const auto wrong = client::Client::connect(server.endpoint(), "guess");
    EXPECT_EQ(refusal([&] { wrong->start_trial(frontier(1, 0.1)); }), wire::UNAUTHENTICATED);
    const auto right = client::Client::connect(server.endpoint(), "s3cret");
    EXPECT_TRUE(right->welcome().authenticated());
    EXPECT_FALSE(right->start_trial(frontier(1, 0.1)).trial_id().empty());
  }
  {
    RunningServer server(test_config(dir / "open"));
    EXPECT_TRUE(client::Client::connect(server.endpoint())->welcome().authenticated()) << "no token: everything is allowed";
  }
  {
    auto config = test_config(dir / "data");
    config.token_file = dir / "token";
    config.reads_need_token = true;
    RunningServer server(config);
    EXPECT_EQ(refusal([&] { client::Client::connect(server.endpoint())->status(); }), wire::UNAUTHENTICATED);
    EXPECT_NO_THROW(client::Client::connect(server.endpoint(), "s3cret")->status());
  }
  fs::remove_all(dir);
}

std::string config_refusal(const server::ServerConfig& config) {
  try {
    server::Server server(config);
  } catch (const server::ConfigError& e) {
    return e.what();
  }
  return "started";
}

TEST(Startup, ANonLoopbackAddressNeedsATokenAndTlsAndSecretsArePrivate) {
  const fs::path dir = temporary_dir("startup");
  auto config = test_config(dir);
  config.listen_host = "0.0.0.0";
  EXPECT_EQ(config_refusal(config), "listen: 0.0.0.0 is not a loopback address; a server reachable from other machines needs --token-file");
  std::ofstream(dir / "token") << "s3cret\n";
  fs::permissions(dir / "token", fs::perms::owner_read | fs::perms::owner_write);
  config.token_file = dir / "token";
  EXPECT_EQ(config_refusal(config),
            "listen: 0.0.0.0 is not a loopback address; the token would cross the network in clear: give --tls-cert and --tls-key, or "
            "--insecure where the port is reachable only from this machine (e.g. a container's port published on 127.0.0.1)");
  config.listen_host = "127.0.0.1";
  fs::permissions(dir / "token", fs::perms::group_read, fs::perm_options::add);
  EXPECT_EQ(config_refusal(config), "token_file: '" + (dir / "token").string() +
                                        "' is open to other users (mode 0640); make it private: chmod 600 '" + (dir / "token").string() + "'");
  config.token_file = dir / "missing-token";
  EXPECT_THROW(server::Server{config}, server::ConfigError);
  EXPECT_TRUE(server::is_loopback("::1"));
  EXPECT_TRUE(server::is_loopback("127.0.0.2"));
  EXPECT_FALSE(server::is_loopback("10.0.0.1"));
  fs::remove_all(dir);
}

TEST(Config, YamlSetsEveryLevelAndNamesTheBadField) {
  const fs::path dir = temporary_dir("config");
  std::ofstream(dir / "good.yaml")
      << "listen: 127.0.0.1:9000\nworkers: 3\ntrial:\n  minutes: 6\n  exploration:\n    frontier:\n      gain_scale: 2.5\n";
  const auto c = server::load_server_config(dir / "good.yaml");
  EXPECT_EQ(c.listen_port, 9000);
  EXPECT_EQ(c.workers, 3);
  EXPECT_EQ(c.default_minutes, 6.0);
  EXPECT_EQ(c.trial.exploration.frontier.gain_scale, 2.5);
  // The printed defaults read back as the same config.
  std::ofstream(dir / "printed.yaml") << server::to_yaml(c);
  EXPECT_EQ(server::to_yaml(server::load_server_config(dir / "printed.yaml")), server::to_yaml(c));

  auto message = [&](const std::string& text) {
    std::ofstream(dir / "bad.yaml") << text;
    try {
      server::load_server_config(dir / "bad.yaml");
    } catch (const server::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("workers: 2\ncolour: blue\n").find("bad.yaml:2: colour: no such field"), std::string::npos)
      << message("workers: 2\ncolour: blue\n");
  EXPECT_NE(message("trial:\n  exploration:\n    frontier:\n      gain_scale: lots\n")
                .find("trial.exploration.frontier.gain_scale: 'lots' is not a number"),
            std::string::npos);
  EXPECT_NE(message("trial:\n  tick_hz: -1\n").find("trial.tick_hz"), std::string::npos);
  EXPECT_NE(message("listen: nowhere\n").find("listen"), std::string::npos);
  EXPECT_NE(message("workers: [1, 2]\n").find("workers: must be a single value"), std::string::npos);
  // Near 4 GiB a chunk size plus the frame's 1 KiB must not wrap around to a small number.
  EXPECT_NE(message("chunk_bytes: 4294967000\n").find("chunk_bytes: must be at least 1024 and leave 1 KiB of a frame"), std::string::npos)
      << message("chunk_bytes: 4294967000\n");
  fs::remove_all(dir);
}

// Each number ServerConfig::fields() lists, one step outside its range at either end, is refused with the
// field's name and the requirement its entry states; the value at a closed end is never refused for its own
// range. Through the YAML file a user writes, not through validate() alone.
TEST(Config, EveryNumberOneStepOutsideItsRangeIsRefusedNamingTheField) {
  const fs::path dir = temporary_dir("config-ranges");
  auto message = [&](const std::string& key, const std::string& value) {
    std::ofstream(dir / "c.yaml") << key << ": " << value << "\n";
    try {
      server::load_server_config(dir / "c.yaml");
    } catch (const server::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  int checked = 0;
  fields::for_each<server::ServerConfig>([&](const auto& field) {
    using T = typename std::remove_cvref_t<decltype(field)>::Type;
    if constexpr (fields::is_number_v<T>) {
      const fields::Range& r = field.range;
      const std::string refusal = fields::join(field.name, ": ", fields::requirement(r, field.unit));  // appended: GCC 12 -Wrestrict
      auto text = [](double v) { return std::is_same_v<T, double> ? fields::format_number(v) : std::to_string(std::int64_t(v)); };
      auto step_below = [&](double v) { return std::is_same_v<T, double> ? std::nextafter(v, -fields::inf) : v - 1; };
      auto step_above = [&](double v) { return std::is_same_v<T, double> ? std::nextafter(v, fields::inf) : v + 1; };
      if (r.lo != -fields::inf && !(std::is_unsigned_v<T> && r.lo == 0)) {
        const double outside = r.lo_open ? r.lo : step_below(r.lo);
        if (!(r.has_extra && r.extra == outside)) {
          EXPECT_NE(message(field.name, text(outside)).find(refusal), std::string::npos)
              << field.name << " = " << text(outside) << ": " << message(field.name, text(outside));
          ++checked;
        }
        if (!r.lo_open) {
          EXPECT_EQ(message(field.name, text(r.lo)).find(refusal), std::string::npos) << field.name << " = " << text(r.lo);
        }
      }
      if (r.hi != fields::inf) {
        const double outside = r.hi_open ? r.hi : step_above(r.hi);
        EXPECT_NE(message(field.name, text(outside)).find(refusal), std::string::npos)
            << field.name << " = " << text(outside) << ": " << message(field.name, text(outside));
        ++checked;
        if (!r.hi_open) {
          EXPECT_EQ(message(field.name, text(r.hi)).find(refusal), std::string::npos) << field.name << " = " << text(r.hi);
        }
      }
    }
  });
  EXPECT_GE(checked, 20) << "the bounds of ServerConfig's numbers";
  fs::remove_all(dir);
}

TEST(Config, EachTrialSettingIsPrintedByTheNameThatSetOptionsAndReportsUse) {
  // --print-config once nested them (trial: exploration: map: resolution_m), and the name --set takes,
  // exploration.map.resolution_m, was nowhere to be read: each is now printed under trial: by that name.
  const std::string yaml = server::to_yaml(server::ServerConfig{});
  std::istringstream lines(yaml);
  std::vector<std::string> printed;
  bool in_trial = false;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("trial:", 0) == 0) {
      in_trial = true;
    } else if (in_trial && line.rfind("  ", 0) == 0) {
      printed.push_back(line.substr(2, line.find(':') - 2));
    } else {
      in_trial = false;
    }
  }
  ASSERT_FALSE(printed.empty());
  EXPECT_EQ(printed.front(), "minutes") << "the default length, which is no setting (its comment says so)";
  printed.erase(printed.begin());
  std::vector<std::string> names;
  for (const auto& s : explorer::trial_settings()) names.push_back(s.name);
  EXPECT_EQ(printed, names);
  EXPECT_NE(yaml.find("\n  exploration.map.resolution_m: 0.05   # in [0.01, 1] m: OctoMap voxel edge\n"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("\n  minutes: 12   # a trial's length when its request gives none (--minutes); not a setting\n"), std::string::npos);
}
