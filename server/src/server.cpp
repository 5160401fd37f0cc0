#include "vemx/server/server.hpp"

#include <utility>  // Boost 1.74's awaitable.hpp uses std::exchange without it

#include <boost/asio.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <thread>

#include "vemx/explorer/trial.hpp"
#include "vemx/memory/checkpoint.hpp"
#include "vemx/model_store/sha256.hpp"
#include "vemx/model_store/store.hpp"
#include "vemx/proto/frame.hpp"
#include "vemx/server/errors.hpp"
#include "vemx/server/stream_hub.hpp"
#include "vemx/server/trial_manager.hpp"
#include "vemx/server/trial_store.hpp"
#include "vemx/sim_trial/sim_trial.hpp"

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

namespace {

/// Roles whose tag is the default checkpoint of a condition, and the architecture each needs.
const std::map<std::string, std::string> kRoles = {{explorer::role_tag("convlstm"), "convlstm"}, {explorer::role_tag("vae"), "vae"}};

std::string read_token(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw ConfigError("token_file: cannot read '" + file.string() + "'");
  std::string token;
  std::getline(in, token);
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) token.pop_back();
  if (token.empty()) throw ConfigError("token_file: '" + file.string() + "' holds no token on its first line");
  return token;
}

/// Compares without an early exit, so the time taken does not tell how much of a guess was right.
bool same_token(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= std::uint8_t(a[i]) ^ std::uint8_t(i < b.size() ? b[i] : 0);
  return diff == 0;
}

void fill(wire::ModelInfo& info, const model_store::Manifest& m, const std::vector<std::string>& tags) {
  info.set_id(m.id);
  info.set_architecture(m.architecture);
  for (const auto& t : tags) info.add_tags(t);
  info.set_input_size(std::uint32_t(m.input_size));
  info.set_training_world(m.training_world);
  info.set_steps(m.steps);
  info.set_final_ssim(m.final_ssim ? *m.final_ssim : std::numeric_limits<double>::quiet_NaN());
  info.set_created_utc(m.created_utc);
  info.set_manifest_json(model_store::to_json(m).dump());
}

void fill(wire::TrialInfo& info, const TrialRecord& r) {
  info.set_trial_id(r.id);
  info.set_state(r.state);
  info.set_world(r.world);
  info.set_condition(r.condition);
  info.set_seed(r.seed);
  info.set_minutes(r.minutes);
  info.set_model(r.model_id);
  info.set_created_utc(r.created_utc);
  info.set_sim_time_s(r.sim_time_s);
  info.set_rooms_explored(std::uint32_t(r.rooms_explored));
  info.set_anomaly_rooms_explored(std::uint32_t(r.anomaly_rooms_explored));
  info.set_end_reason(r.end_reason);
  info.set_error(r.error);
}

}  // namespace

struct Server::Impl {
  explicit Impl(ServerConfig c)
      : config((validate(c), std::move(c))),
        token(config.token_file.empty() ? std::string() : read_token(config.token_file)),
        trials(config.data_dir),
        models(config.data_dir / "models"),
        hub(config.max_frame_bytes),
        manager((seed_default_models(), config), trials, models, hub, host),
        acceptor(io),
        started(Clock::now()) {
    // Open the listening socket last, so that a refused start leaves nothing bound.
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

  /// Puts every shipped checkpoint into the store and tags it with its name, unless the tag points
  /// elsewhere already (a researcher's swap survives restarts).
  int seed_default_models() {
    const int closed = trials.close_unfinished();
    if (closed > 0) spdlog::warn("{} trial(s) left unfinished by the last run marked interrupted or cancelled", closed);
    std::error_code ec;
    if (config.default_models_dir.empty() || !std::filesystem::is_directory(config.default_models_dir, ec)) return 0;
    int seeded = 0;
    for (const auto& entry : std::filesystem::directory_iterator(config.default_models_dir)) {
      if (entry.path().extension() != ".pt") continue;
      const std::string tag = entry.path().stem().string();
      try {
        models.resolve(tag);
        continue;  // already tagged
      } catch (const model_store::StoreError&) {
      }
      try {
        const model_store::CheckpointFile checkpoint = model_store::read_checkpoint_file(entry.path());
        models.tag(models.put(checkpoint.weights, checkpoint.manifest), tag);
        ++seeded;
      } catch (const std::exception& e) {
        spdlog::warn("default model {}: not stored: {}", entry.path().filename().string(), e.what());
      }
    }
    return seeded;
  }

  ServerConfig config;
  std::string token;
  TrialStore trials;
  model_store::ModelStore models;
  StreamHub hub;
  sim_trial::SimHost host;  // the robots trials run on: the simulator, shipped worlds only
  TrialManager manager;
  asio::io_context io;
  tcp::acceptor acceptor;
  Clock::time_point started;
  std::atomic<int> connections{0};
  std::atomic<bool> stopping{false};
  std::mutex sessions_mutex;
  std::set<std::shared_ptr<struct Session>> sessions;

  asio::awaitable<void> accept_loop();
  std::set<std::shared_ptr<struct Session>> open_sessions() {
    std::lock_guard lock(sessions_mutex);
    return sessions;
  }
};

// ---- one connection ----------------------------------------------------------------------------------

struct Session : std::enable_shared_from_this<Session> {
  Session(Server::Impl& s, tcp::socket sock) : server(s), socket(std::move(sock)), wake(socket.get_executor()), decoder(s.config.max_frame_bytes) {}

  void start() {
    std::weak_ptr<Session> weak = shared_from_this();
    outbox = std::make_shared<Outbox>(std::size_t(server.config.subscriber_queue), [weak] {
      if (auto self = weak.lock()) asio::post(self->socket.get_executor(), [self] { self->wake.cancel(); });
    });
    wake.expires_at(Clock::time_point::max());
    asio::co_spawn(socket.get_executor(), reader(shared_from_this()), asio::detached);
    asio::co_spawn(socket.get_executor(), writer(shared_from_this()), asio::detached);
  }

  /// Ends the connection at once (from the session's strand).
  void close() {
    if (closed) return;
    closed = true;
    server.hub.drop(outbox.get());
    outbox->close();
    boost::system::error_code ec;
    socket.shutdown(tcp::socket::shutdown_both, ec);
    socket.close(ec);
    wake.cancel();
    uploads.clear();
    --server.connections;
    std::lock_guard lock(server.sessions_mutex);
    server.sessions.erase(shared_from_this());
  }

  /// `self` keeps the session alive while the coroutine runs.
  asio::awaitable<void> reader([[maybe_unused]] std::shared_ptr<Session> self) {
    std::vector<char> buffer(64 * 1024);
    for (;;) {
      boost::system::error_code ec;
      const std::size_t n = co_await socket.async_read_some(asio::buffer(buffer), asio::redirect_error(asio::use_awaitable, ec));
      if (ec) {
        if (ec == asio::error::eof && decoder.mid_frame() && !closed) {
          fatal(0, wire::TRUNCATED_FRAME, "frame: the connection ended inside a frame");
        } else if (!closing) {
          close();
        }
        co_return;
      }
      decoder.feed(buffer.data(), n);
      try {
        while (!closing) {
          auto payload = decoder.next();
          if (!payload) break;
          on_frame(*payload);
        }
      } catch (const proto::FrameError& e) {
        fatal(0, e.code(), e.what());
      }
      if (closing) co_return;
    }
  }

  asio::awaitable<void> writer([[maybe_unused]] std::shared_ptr<Session> self) {
    std::vector<std::string> frames;
    std::vector<asio::const_buffer> buffers;
    while (!closed) {
      frames.clear();
      if (!outbox->take(frames)) {
        if (closing) {  // everything owed is written: now hang up
          close();
          co_return;
        }
        boost::system::error_code ec;
        co_await wake.async_wait(asio::redirect_error(asio::use_awaitable, ec));
        continue;
      }
      buffers.clear();
      for (const auto& f : frames) buffers.push_back(asio::buffer(f));
      boost::system::error_code ec;
      co_await asio::async_write(socket, buffers, asio::redirect_error(asio::use_awaitable, ec));
      if (ec) {
        close();
        co_return;
      }
    }
  }

  // ---- answers ----

  void send(std::uint64_t request_id, wire::Envelope& envelope) {
    envelope.set_request_id(request_id);
    outbox->push_response(proto::encode_frame(envelope, server.config.max_frame_bytes));
  }
  void error(std::uint64_t request_id, wire::ErrorCode code, const std::string& message) {
    wire::Envelope e;
    e.mutable_error()->set_code(code);
    e.mutable_error()->set_message(message);
    send(request_id, e);
  }
  /// Answers with an error, then closes once it is written: the stream cannot be trusted any more. With
  /// `after_telemetry` the error goes behind every queued event (the server's goodbye).
  void fatal(std::uint64_t request_id, wire::ErrorCode code, const std::string& message, bool after_telemetry = false) {
    spdlog::debug("connection closed: {}", message);
    if (after_telemetry) {
      wire::Envelope e;
      e.mutable_error()->set_code(code);
      e.mutable_error()->set_message(message);
      e.set_request_id(request_id);
      outbox->push_telemetry(proto::encode_frame(e, server.config.max_frame_bytes), nullptr, true);
    } else {
      error(request_id, code, message);
    }
    closing = true;
    asio::post(socket.get_executor(), [self = shared_from_this()] { self->wake.cancel(); });
  }
  void send_file(std::uint64_t request_id, const std::string& name, const char* data, std::size_t size) {
    const std::size_t chunk = server.config.chunk_bytes;
    std::size_t offset = 0;
    do {
      const std::size_t n = std::min(chunk, size - offset);
      wire::Envelope e;
      auto* c = e.mutable_file_chunk();
      c->set_name(name);
      c->set_offset(offset);
      c->set_data(data + offset, n);
      offset += n;
      c->set_last(offset == size);
      send(request_id, e);
    } while (offset < size);
  }

  // ---- requests ----

  void on_frame(const std::string& payload) {
    wire::Envelope request;
    try {
      request = proto::decode_envelope(payload);
    } catch (const proto::FrameError& e) {
      error(0, e.code(), e.what());
      return;
    }
    const std::uint64_t id = request.request_id();
    try {
      dispatch(id, request);
    } catch (const ServerError& e) {
      error(id, e.code(), e.what());
    } catch (const proto::FrameError& e) {
      error(id, e.code(), e.what());
    } catch (const std::exception& e) {
      spdlog::error("request {} ({}): {}", id, proto::body_name(request), e.what());
      error(id, wire::INTERNAL, e.what());
    }
  }

  void require_token(const char* operation) const {
    if (!authenticated)
      throw ServerError(wire::UNAUTHENTICATED, std::string(operation) + ": needs the server's token (give it in Hello)");
  }
  void require_read(const char* operation) const {
    if (server.config.reads_need_token) require_token(operation);
  }

  void dispatch(std::uint64_t id, const wire::Envelope& request) {
    using B = wire::Envelope::BodyCase;
    const B body = request.body_case();
    if (body == B::kHello) return hello(id, request.hello());
    if (!hello_done) {
      if (body == B::BODY_NOT_SET) throw ServerError(wire::UNKNOWN_MESSAGE, "envelope: no message in it (or one this server does not know)");
      throw ServerError(wire::HELLO_REQUIRED, proto::body_name(request) + ": send Hello first");
    }
    switch (body) {
      case B::kStatusRequest: return status(id);
      case B::kStartTrial: return start_trial(id, request.start_trial());
      case B::kStopTrial: return stop_trial(id, request.stop_trial());
      case B::kListTrials: return list_trials(id, request.list_trials());
      case B::kSubscribe: return subscribe(id, request.subscribe());
      case B::kUnsubscribe: return unsubscribe(id, request.unsubscribe());
      case B::kGetReport: return get_report(id, request.get_report());
      case B::kListModels: return list_models(id);
      case B::kUploadModel: return upload_model(id, request.upload_model());
      case B::kUploadChunk: return upload_chunk(id, request.upload_chunk());
      case B::kDownloadModel: return download_model(id, request.download_model());
      case B::kTagModel: return tag_model(id, request.tag_model());
      case B::kSwapModel: return swap_model(id, request.swap_model());
      case B::BODY_NOT_SET:
        throw ServerError(wire::UNKNOWN_MESSAGE, "envelope: no message in it (or one this server does not know)");
      default:
        throw ServerError(wire::UNKNOWN_MESSAGE, proto::body_name(request) + ": a message only a server sends");
    }
  }

  void hello(std::uint64_t id, const wire::Hello& h) {
    if (hello_done) throw ServerError(wire::HELLO_REQUIRED, "hello: this connection has already said Hello");
    bool speaks = false;
    for (int v : h.versions()) speaks |= v == proto::kProtocolVersion;
    if (!speaks) return fatal(id, wire::VERSION_MISMATCH, "hello.versions: this server speaks protocol version 1 only");
    hello_done = true;
    authenticated = server.token.empty() || same_token(h.token(), server.token);
    wire::Envelope e;
    auto* w = e.mutable_welcome();
    w->set_version(proto::kProtocolVersion);
    w->set_server_version(kServerVersion);
    for (const char* c : {"trials", "streams", "reports", "models"}) w->add_capabilities(c);
    for (const auto& c : server.host.info().capabilities) w->add_capabilities(c);
    for (const char* c : {"condition:frontier", "condition:vae", "condition:lstm-inference", "condition:lstm-learning", "hot-swap"})
      w->add_capabilities(c);
    w->set_authenticated(authenticated);
    w->set_max_frame_bytes(server.config.max_frame_bytes);
    w->set_chunk_bytes(server.config.chunk_bytes);
    send(id, e);
  }

  void status(std::uint64_t id) {
    require_read("status");
    wire::Envelope e;
    auto* s = e.mutable_status();
    const TrialCounts counts = server.manager.counts();
    s->set_server_version(kServerVersion);
    s->set_uptime_s(std::chrono::duration<double>(Clock::now() - server.started).count());
    s->set_trials_running(std::uint32_t(counts.running));
    s->set_trials_queued(std::uint32_t(counts.queued));
    s->set_trials_ended(std::uint32_t(server.trials.count_ended()));
    s->set_workers(std::uint32_t(server.manager.workers()));
    s->set_queue_capacity(std::uint32_t(server.manager.queue_capacity()));
    s->set_connections(std::uint32_t(server.connections.load()));
    s->set_subscriptions(std::uint32_t(server.hub.subscriptions()));
    s->set_load(double(counts.running) / std::max(1, server.manager.workers()));
    for (const auto& m : server.models.list()) fill(*s->add_models(), m, server.models.tags_of(m.id));
    for (const auto& w : server.host.info().worlds) s->add_worlds(w);
    for (const char* c : {"frontier", "vae", "lstm-inference", "lstm-learning"}) s->add_conditions(c);
    send(id, e);
  }

  void start_trial(std::uint64_t id, const wire::StartTrial& r) {
    require_token("start_trial");
    TrialRequest request{r.world(), r.condition(), r.seed(), r.minutes(), r.model(), {r.options().begin(), r.options().end()}};
    const auto [trial_id, position] = server.manager.start(request);
    wire::Envelope e;
    e.mutable_trial_started()->set_trial_id(trial_id);
    e.mutable_trial_started()->set_queue_position(std::uint32_t(position));
    send(id, e);
  }

  void stop_trial(std::uint64_t id, const wire::StopTrial& r) {
    require_token("stop_trial");
    const std::string state = server.manager.stop(r.trial_id());
    wire::Envelope e;
    e.mutable_trial_stopping()->set_trial_id(r.trial_id());
    e.mutable_trial_stopping()->set_state(state);
    send(id, e);
  }

  void list_trials(std::uint64_t id, const wire::ListTrials& r) {
    require_read("list_trials");
    wire::Envelope e;
    for (const auto& record : server.manager.list(r.limit() == 0 ? 100 : std::min<std::size_t>(r.limit(), 100000)))
      fill(*e.mutable_trial_list()->add_trials(), record);
    send(id, e);
  }

  void subscribe(std::uint64_t id, const wire::Subscribe& r) {
    require_read("subscribe");
    StreamMask mask = 0;
    for (int s : r.streams()) {
      if (s <= wire::STREAM_UNSPECIFIED || s > wire::FRAMES) throw ServerError(wire::INVALID_ARGUMENT, "subscribe.streams: unknown stream " + std::to_string(s));
      mask |= stream_bit(wire::Stream(s));
    }
    if (mask == 0) mask = stream_bit(wire::SSIM) | stream_bit(wire::POSE) | stream_bit(wire::EVENTS);
    double period = r.map_period_s() == 0.0 ? 2.0 : r.map_period_s();
    if (!(period >= 0.2) || !std::isfinite(period)) throw ServerError(wire::INVALID_ARGUMENT, "subscribe.map_period_s: must be at least 0.2 s");
    if (!r.trial_id().empty() && !server.trials.get(r.trial_id()))
      throw ServerError(wire::NOT_FOUND, "subscribe.trial_id: no trial '" + r.trial_id() + "'");
    const std::uint64_t subscription = server.hub.reserve_id();
    wire::Envelope e;
    e.mutable_subscribed()->set_subscription_id(subscription);
    send(id, e);  // before the first event can be queued
    server.hub.subscribe(subscription, outbox, id, r.trial_id(), mask, period);
  }

  void unsubscribe(std::uint64_t id, const wire::Unsubscribe& r) {
    if (!server.hub.unsubscribe(r.subscription_id(), outbox.get()))
      throw ServerError(wire::NOT_FOUND, "unsubscribe.subscription_id: no subscription " + std::to_string(r.subscription_id()) + " on this connection");
    wire::Envelope e;
    e.mutable_unsubscribed()->set_subscription_id(r.subscription_id());
    send(id, e);
  }

  void get_report(std::uint64_t id, const wire::GetReport& r) {
    require_read("get_report");
    const auto record = server.manager.get(r.trial_id());
    if (!record) throw ServerError(wire::NOT_FOUND, "get_report.trial_id: no trial '" + r.trial_id() + "'");
    const auto report = server.trials.report(r.trial_id());
    if (!report) throw ServerError(wire::FAILED_PRECONDITION, "get_report.trial_id: trial " + r.trial_id() + " has no report (" + record->state + ")");
    const nlohmann::json json = nlohmann::json::parse(report->json);
    wire::Envelope e;
    auto* h = e.mutable_report_header();
    fill(*h->mutable_trial(), *record);
    const auto& s = json.at("summary");
    h->set_sim_time_s(s.value("sim_time_s", 0.0));
    h->set_wall_time_s(s.value("wall_time_s", 0.0));
    h->set_path_length_m(s.value("path_length_m", 0.0));
    h->set_coverage_m2(s.value("coverage_m2", 0.0));
    h->set_bumps(s.value("bumps", 0u));
    for (const auto& room : json.at("rooms")) {
      auto* v = h->add_rooms();
      v->set_id(room.value("id", ""));
      v->set_kind(room.value("kind", ""));
      v->set_anomalous(room.value("anomalous", false));
      v->set_explored(room.value("explored", false));
      v->set_entered_s(room.value("entered_s", 0.0));
      const auto explored_s = room.find("explored_s");
      v->set_explored_s(explored_s != room.end() && explored_s->is_number() ? explored_s->get<double>() : std::numeric_limits<double>::quiet_NaN());
      v->set_time_inside_s(room.value("time_inside_s", 0.0));
    }
    // A report larger than one chunk travels only as the file report.json.
    if (report->json.size() <= server.config.chunk_bytes) h->set_report_json(report->json);
    if (r.include_files()) {
      auto* f = h->add_files();
      f->set_name("report.json");
      f->set_size(report->json.size());
      f->set_sha256(model_store::sha256_hex(report->json.data(), report->json.size()));
      f = h->add_files();
      f->set_name("map.png");
      f->set_size(report->png.size());
      f->set_sha256(model_store::sha256_hex(report->png.data(), report->png.size()));
    }
    send(id, e);
    if (r.include_files()) {
      send_file(id, "report.json", report->json.data(), report->json.size());
      send_file(id, "map.png", reinterpret_cast<const char*>(report->png.data()), report->png.size());
    }
  }

  void list_models(std::uint64_t id) {
    require_read("list_models");
    wire::Envelope e;
    for (const auto& m : server.models.list()) fill(*e.mutable_model_list()->add_models(), m, server.models.tags_of(m.id));
    send(id, e);
  }

  struct Upload {
    std::uint64_t size = 0;
    std::string sha256;
    model_store::Manifest manifest;
    std::string tag;
    std::vector<char> data;
  };

  static constexpr std::uint64_t kMaxUploadBytes = 1ull << 30;
  static constexpr std::size_t kMaxUploadsPerConnection = 4;

  void upload_model(std::uint64_t id, const wire::UploadModel& r) {
    require_token("upload_model");
    if (r.size() == 0 || r.size() > kMaxUploadBytes) throw ServerError(wire::INVALID_ARGUMENT, "upload_model.size: must be in [1, 1 GiB]");
    if (r.sha256().size() != 64 || r.sha256().find_first_not_of("0123456789abcdef") != std::string::npos)
      throw ServerError(wire::INVALID_ARGUMENT, "upload_model.sha256: must be 64 lowercase hex digits");
    if (uploads.size() >= kMaxUploadsPerConnection) throw ServerError(wire::FAILED_PRECONDITION, "upload_model: 4 uploads are already open on this connection");
    Upload u;
    try {
      nlohmann::json manifest = nlohmann::json::parse(r.manifest_json());
      if (manifest.is_object() && !manifest.contains("id")) manifest["id"] = r.sha256();
      u.manifest = model_store::manifest_from_json(manifest);
    } catch (const std::exception& e) {
      throw ServerError(wire::INVALID_ARGUMENT, std::string("upload_model.manifest_json: ") + e.what());
    }
    if (!r.tag().empty() && (r.tag().size() > 64 || r.tag().find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789-_.") != std::string::npos))
      throw ServerError(wire::INVALID_ARGUMENT, "upload_model.tag: use 1-64 characters of a-z, 0-9, '-', '_' and '.'");
    if (const auto role = kRoles.find(r.tag()); role != kRoles.end() && role->second != u.manifest.architecture)
      throw ServerError(wire::INCOMPATIBLE_MODEL, "upload_model.tag: " + r.tag() + " needs a " + role->second + " model, this is a " + u.manifest.architecture);
    u.size = r.size();
    u.sha256 = r.sha256();
    u.tag = r.tag();
    u.data.reserve(std::size_t(std::min<std::uint64_t>(r.size(), 64u << 20)));
    const std::uint64_t upload_id = next_upload++;
    uploads[upload_id] = std::move(u);
    wire::Envelope e;
    e.mutable_upload_ready()->set_upload_id(upload_id);
    e.mutable_upload_ready()->set_chunk_bytes(server.config.chunk_bytes);
    send(id, e);
  }

  void upload_chunk(std::uint64_t id, const wire::UploadChunk& r) {
    require_token("upload_chunk");
    const auto it = uploads.find(r.upload_id());
    if (it == uploads.end()) throw ServerError(wire::NOT_FOUND, "upload_chunk.upload_id: no upload " + std::to_string(r.upload_id()) + " open on this connection");
    Upload& u = it->second;
    auto refuse = [&](wire::ErrorCode code, const std::string& message) {
      uploads.erase(it);
      throw ServerError(code, message);
    };
    if (r.offset() != u.data.size()) refuse(wire::INVALID_ARGUMENT, "upload_chunk.offset: " + std::to_string(r.offset()) + ", expected " + std::to_string(u.data.size()));
    if (u.data.size() + r.data().size() > u.size) refuse(wire::INVALID_ARGUMENT, "upload_chunk.data: more bytes than upload_model.size");
    u.data.insert(u.data.end(), r.data().begin(), r.data().end());
    if (!r.last()) return;
    if (u.data.size() != u.size) refuse(wire::INVALID_ARGUMENT, "upload_chunk.last: " + std::to_string(u.data.size()) + " bytes of " + std::to_string(u.size));
    const std::string digest = model_store::sha256_hex(u.data.data(), u.data.size());
    if (digest != u.sha256) refuse(wire::CHECKSUM_MISMATCH, "upload: the bytes hash to " + digest + ", not the declared sha256");
    try {
      memory::check_checkpoint(u.manifest.architecture, u.manifest.hyperparameters, u.data);
    } catch (const std::exception& e) {  // a shape mismatch, or an archive torch cannot read at all
      refuse(wire::INCOMPATIBLE_MODEL, std::string("upload: ") + e.what());
    }
    Upload done = std::move(u);
    uploads.erase(it);
    std::string model_id;
    try {
      model_id = server.models.put(done.data, done.manifest);
      if (!done.tag.empty()) server.models.tag(model_id, done.tag);
    } catch (const model_store::StoreError& e) {  // the upload was valid: the store failed to keep it
      throw ServerError(wire::INTERNAL, std::string("upload: ") + e.what());
    }
    spdlog::info("model {} stored ({}{})", model_id.substr(0, 12), done.manifest.architecture, done.tag.empty() ? "" : ", tagged " + done.tag);
    wire::Envelope e;
    fill(*e.mutable_model_stored()->mutable_model(), server.models.manifest(model_id), server.models.tags_of(model_id));
    send(id, e);
  }

  model_store::Manifest find_model(const std::string& field, const std::string& reference) {
    try {
      return server.models.manifest(reference);
    } catch (const model_store::StoreError& e) {
      throw ServerError(wire::NOT_FOUND, field + ": " + e.what());
    }
  }

  void download_model(std::uint64_t id, const wire::DownloadModel& r) {
    require_read("download_model");
    const model_store::Manifest m = find_model("download_model.model", r.model());
    std::vector<char> weights;
    try {
      weights = server.models.weights(m.id);
    } catch (const model_store::StoreError& e) {
      throw ServerError(wire::INTERNAL, std::string("download_model: ") + e.what());
    }
    wire::Envelope e;
    fill(*e.mutable_model_header()->mutable_model(), m, server.models.tags_of(m.id));
    e.mutable_model_header()->set_size(weights.size());
    send(id, e);
    send_file(id, m.id + ".pt", weights.data(), weights.size());
  }

  void tag_model(std::uint64_t id, const wire::TagModel& r) {
    require_token("tag_model");
    const model_store::Manifest m = find_model("tag_model.model", r.model());
    if (const auto role = kRoles.find(r.tag()); role != kRoles.end() && role->second != m.architecture)
      throw ServerError(wire::INCOMPATIBLE_MODEL, "tag_model.tag: " + r.tag() + " needs a " + role->second + " model, this is a " + m.architecture);
    try {
      server.models.tag(m.id, r.tag());
    } catch (const model_store::StoreError& e) {
      throw ServerError(wire::INVALID_ARGUMENT, std::string("tag_model.tag: ") + e.what());
    }
    wire::Envelope e;
    fill(*e.mutable_model_tagged()->mutable_model(), m, server.models.tags_of(m.id));
    send(id, e);
  }

  void swap_model(std::uint64_t id, const wire::SwapModel& r) {
    require_token("swap_model");
    const model_store::Manifest m = find_model("swap_model.model", r.model());
    wire::Envelope e;
    auto* s = e.mutable_model_swapped();
    s->set_model_id(m.id);
    if (!r.trial_id().empty()) {
      server.manager.swap_model(r.trial_id(), m.id);
      s->set_trial_id(r.trial_id());
    } else {
      const auto role = kRoles.find(r.role());
      if (role == kRoles.end()) throw ServerError(wire::INVALID_ARGUMENT, "swap_model.role: '" + r.role() + "' is not a role (baseline-convlstm, baseline-vae)");
      if (role->second != m.architecture)
        throw ServerError(wire::INCOMPATIBLE_MODEL, "swap_model.model: " + r.role() + " needs a " + role->second + " model, this is a " + m.architecture);
      server.models.tag(m.id, r.role());
      s->set_role(r.role());
    }
    send(id, e);
  }

  Server::Impl& server;
  tcp::socket socket;
  asio::steady_timer wake;
  proto::FrameDecoder decoder;
  std::shared_ptr<Outbox> outbox;
  bool hello_done = false;
  bool authenticated = false;
  bool closing = false;  ///< an answer is owed, then the connection closes
  bool closed = false;
  std::map<std::uint64_t, Upload> uploads;
  std::uint64_t next_upload = 1;
};

asio::awaitable<void> Server::Impl::accept_loop() {
  while (!stopping) {
    boost::system::error_code ec;
    tcp::socket socket = co_await acceptor.async_accept(asio::make_strand(io), asio::redirect_error(asio::use_awaitable, ec));
    if (ec) {
      if (stopping || ec == asio::error::operation_aborted) co_return;
      spdlog::warn("accept: {}", ec.message());
      continue;
    }
    socket.set_option(tcp::no_delay(true), ec);
    auto session = std::make_shared<Session>(*this, std::move(socket));
    {
      std::lock_guard lock(sessions_mutex);
      sessions.insert(session);
    }
    ++connections;
    session->start();
  }
}

Server::Server(ServerConfig config) {
  if (!is_loopback(config.listen_host) && config.token_file.empty())
    throw ConfigError("listen: " + config.listen_host + " is not a loopback address; a server reachable from other machines needs --token-file");
  impl_ = std::make_unique<Impl>(std::move(config));
}

Server::~Server() {
  stop();
  impl_->manager.shutdown();
}

void Server::run() {
  Impl& s = *impl_;
  asio::co_spawn(s.io, s.accept_loop(), asio::detached);
  spdlog::info("vemx-server {} listening on {}:{} ({} trial workers, data in {})", kServerVersion, s.config.listen_host, port(),
               s.manager.workers(), s.config.data_dir.string());
  std::vector<std::thread> threads;
  for (int i = 1; i < s.config.io_threads; ++i) threads.emplace_back([&] { s.io.run(); });
  s.io.run();
  for (auto& t : threads) t.join();
}

void Server::stop() {
  Impl& s = *impl_;
  if (s.stopping.exchange(true)) return;
  spdlog::info("stopping: interrupting running trials");
  s.manager.shutdown();  // partial reports stored first, while connections still stand
  // Every connection gets what it is owed (the end events of the interrupted trials among it) and a
  // SHUTTING_DOWN error, then closes; the loop ends when all have closed, or after two seconds.
  asio::post(s.io, [&s] {
    boost::system::error_code ec;
    s.acceptor.close(ec);
    for (const auto& session : s.open_sessions())
      asio::post(session->socket.get_executor(), [session] {
        if (!session->closed && !session->closing) session->fatal(0, wire::SHUTTING_DOWN, "the server is stopping", true);
      });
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
      for (const auto& session : open) asio::post(session->socket.get_executor(), [session] { session->close(); });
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
