#include "vemx/server/request_handler.hpp"

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <type_traits>

#include "vemx/common/conditions.hpp"
#include "vemx/common/robot_kinds.hpp"
#include "vemx/common/token_file.hpp"
#include "vemx/explorer/trial.hpp"
#include "vemx/memory/novelty_model.hpp"
#include "vemx/model_store/sha256.hpp"
#include "vemx/proto/frame.hpp"
#include "vemx/ros2_host/ros2_host.hpp"
#include "vemx/server/errors.hpp"
#include "vemx/server/server.hpp"
#include "vemx/sim_host/sim_host.hpp"
#include "wire_mapping.hpp"
#include "worlds_folder.hpp"

namespace vemx::server {

namespace {

using Clock = std::chrono::steady_clock;

/// Roles: the reserved tags naming the memory conditions' default checkpoints (baseline-convlstm,
/// baseline-vae), and the architecture each needs; one per architecture a condition takes (PROTOCOL.md §5.4),
/// not per architecture of memory's registry (its convlstm_code serves the tools only).
const std::map<std::string, std::string>& roles() {
  static const std::map<std::string, std::string> roles = [] {
    std::map<std::string, std::string> out;
    for (const ConditionSpec& c : kConditionSpecs)
      if (!c.architecture.empty()) out[explorer::role_tag(std::string(c.architecture))] = std::string(c.architecture);
    return out;
  }();
  return roles;
}

/// "baseline-convlstm, baseline-vae": the roles, for a refusal.
std::string role_list() {
  std::string out;
  for (const auto& [role, architecture] : roles()) out += (out.empty() ? "" : ", ") + role;
  return out;
}

std::string read_token(const std::filesystem::path& file) {
  if (file.empty()) return {};
  require_private_file(file, "token_file");
  const std::optional<std::string> token = read_token_file(file);
  if (!token) throw ConfigError("token_file: cannot read '" + file.string() + "'");
  if (token->empty()) throw ConfigError("token_file: '" + file.string() + "' holds no token on its first line");
  return *token;
}

/// Compares without an early exit, so the time taken does not tell how much of a guess was right.
bool same_token(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= std::uint8_t(a[i]) ^ std::uint8_t(i < b.size() ? b[i] : 0);
  return diff == 0;
}

/// Why a request that needs the token is refused: no token given, or a wrong one; and the way out, the
/// clients' --token-file (PROTOCOL.md §4 quotes both).
std::string token_refusal(const std::string& body, bool token_given) {
  if (token_given)
    return body +
           ": needs the server's token, and the token given is wrong: check the file given with --token-file (its first line must be the "
           "server's token)";
  return body + ": needs the server's token, and no token was given: give the server's token file with --token-file FILE";
}

bool valid_tag(const std::string& tag) {
  return !tag.empty() && tag.size() <= 64 && tag.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789-_.") == std::string::npos;
}
constexpr const char* kTagRule = "use 1-64 characters of a-z, 0-9, '-', '_' and '.'";

/// `text` with every byte that does not start a well-formed UTF-8 sequence (RFC 3629: no overlong forms, no
/// surrogates, nothing above U+10FFFF) replaced by U+FFFD: a message that quotes a client's bytes, or a
/// library's message that cut them (a JSON parser's "last read"), must still be a protobuf string.
std::string as_utf8(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  std::size_t i = 0;
  while (i < text.size()) {
    const auto b = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
    const unsigned char lead = b(i);
    std::size_t n = 0;
    unsigned char lo = 0x80, hi = 0xBF;  // the range of the second byte
    if (lead < 0x80)
      n = 1;
    else if (lead >= 0xC2 && lead <= 0xDF)
      n = 2;
    else if (lead >= 0xE0 && lead <= 0xEF)
      n = 3, lo = lead == 0xE0 ? 0xA0 : 0x80, hi = lead == 0xED ? 0x9F : 0xBF;
    else if (lead >= 0xF0 && lead <= 0xF4)
      n = 4, lo = lead == 0xF0 ? 0x90 : 0x80, hi = lead == 0xF4 ? 0x8F : 0xBF;
    bool ok = n > 0 && i + n <= text.size();
    for (std::size_t k = 1; ok && k < n; ++k) ok = k == 1 ? b(i + 1) >= lo && b(i + 1) <= hi : (b(i + k) & 0xC0) == 0x80;
    if (ok) {
      out.append(text.substr(i, n));
      i += n;
    } else {
      out.append("\xEF\xBF\xBD");
      ++i;
    }
  }
  return out;
}

/// `text` cut to at most `limit` bytes, on a UTF-8 character boundary (an Error's message must stay UTF-8).
std::string_view clipped(std::string_view text, std::size_t limit) {
  if (text.size() <= limit) return text;
  std::size_t n = limit;
  while (n > 0 && (static_cast<unsigned char>(text[n]) & 0xC0) == 0x80) --n;
  return text.substr(0, n);
}

}  // namespace

// ---- the shared state ----------------------------------------------------------------------------------

namespace {
/// The hosts of the robots the config allows, with `extra` (a test's) in place of the one of its kind.
explorer::RobotHosts make_hosts(const ServerConfig& config, std::unique_ptr<explorer::RobotHost> extra) {
  explorer::RobotHosts hosts;
  for (const std::string& kind : config.robots) {
    if (kind == kSimRobot) hosts.add(std::make_unique<WorldsFolderHost>(resolved_worlds_dir(config), config.worlds_dir.empty()));
    if (kind == kRos2Robot) hosts.add(std::make_unique<ros2_host::Ros2Host>(config.ros2_robot));
  }
  if (extra) hosts.add(std::move(extra));
  return hosts;
}
}  // namespace

ServerState::ServerState(ServerConfig c, std::unique_ptr<explorer::RobotHost> robot_host)
    : config((validate(c), std::move(c))),
      token(read_token(config.token_file)),
      data_lock(config.data_dir),
      trials(config.data_dir),
      models(config.data_dir / "models", &memory::is_architecture),
      memories(config.data_dir, models, &measure_on_held_out_drive),
      hub(config.max_frame_bytes),
      hosts(make_hosts(config, std::move(robot_host))),
      manager((seed_default_models(), config), trials, models, memories, hub, hosts),
      uploads_dir(config.data_dir / "uploads") {
  std::error_code ec;
  std::filesystem::remove_all(uploads_dir, ec);  // spool files of uploads a crash left open
  std::filesystem::create_directories(uploads_dir, ec);
  if (ec) throw std::runtime_error("data: cannot create '" + uploads_dir.string() + "': " + ec.message());
}

Upload::Upload(const std::filesystem::path& spool_file, std::atomic<std::uint64_t>& spool_bytes, std::uint64_t reserved)
    : spool(spool_file), out(spool_file, std::ios::binary | std::ios::trunc), spool_bytes_(spool_bytes), reserved_(reserved) {}

Upload::~Upload() {
  spool_bytes_ -= reserved_;
  out.close();
  std::error_code ec;
  std::filesystem::remove(spool, ec);
}

/// Puts every shipped checkpoint into the store and tags it with its name, unless the tag points elsewhere
/// already (a researcher's swap survives restarts).
int ServerState::seed_default_models() {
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
      const model_store::CheckpointFile checkpoint = model_store::read_checkpoint_file(entry.path(), &memory::is_architecture);
      models.tag(models.put(checkpoint.weights, checkpoint.manifest), tag);
      ++seeded;
    } catch (const std::exception& e) {
      spdlog::warn("default model {}: not stored: {}", entry.path().filename().string(), e.what());
    }
  }
  return seeded;
}

// ---- framing of answers --------------------------------------------------------------------------------

namespace {
/// A request table row's handler: `Handler` given the request's id, its body (read with `Body`, the
/// Envelope's accessor; none for the requests without fields) and the connection.
template <auto Handler, auto Body = nullptr>
void call(const RequestHandler& handler, const wire::Envelope& request, ConnectionState& c) {
  if constexpr (std::is_null_pointer_v<decltype(Body)>)
    (handler.*Handler)(request.request_id(), c);
  else
    (handler.*Handler)(request.request_id(), (request.*Body)(), c);
}
}  // namespace

const RequestHandler::Request* RequestHandler::request_of(wire::Envelope::BodyCase body) {
  using B = wire::Envelope::BodyCase;
  using E = wire::Envelope;
  using H = RequestHandler;
  // The bodies a client may send, each once (PROTOCOL.md §4 for the access); the others, and an unknown one,
  // are refused with UNKNOWN_MESSAGE (§2).
  static constexpr Request kRequests[] = {
      {B::kHello, Access::open, &call<&H::hello, &E::hello>},  // it brings the token
      {B::kStatusRequest, Access::read, &call<&H::status>},
      {B::kStartTrial, Access::mutating, &call<&H::start_trial, &E::start_trial>},
      {B::kStopTrial, Access::mutating, &call<&H::stop_trial, &E::stop_trial>},
      {B::kListTrials, Access::read, &call<&H::list_trials, &E::list_trials>},
      {B::kSubscribe, Access::read, &call<&H::subscribe, &E::subscribe>},
      {B::kUnsubscribe, Access::open, &call<&H::unsubscribe, &E::unsubscribe>},  // only the connection's own subscriptions
      {B::kGetReport, Access::read, &call<&H::get_report, &E::get_report>},
      {B::kListModels, Access::read, &call<&H::list_models>},
      {B::kUploadModel, Access::mutating, &call<&H::upload_model, &E::upload_model>},
      {B::kUploadChunk, Access::mutating, &call<&H::upload_chunk, &E::upload_chunk>},
      {B::kDownloadModel, Access::read, &call<&H::download_model, &E::download_model>},
      {B::kTagModel, Access::mutating, &call<&H::tag_model, &E::tag_model>},
      {B::kSwapModel, Access::mutating, &call<&H::swap_model, &E::swap_model>},
      {B::kCreateMemory, Access::mutating, &call<&H::create_memory, &E::create_memory>},
      {B::kListMemories, Access::read, &call<&H::list_memories>},
      {B::kGetMemoryHistory, Access::read, &call<&H::memory_history, &E::get_memory_history>},
      {B::kSnapshotMemory, Access::mutating, &call<&H::snapshot_memory, &E::snapshot_memory>},
      {B::kResetMemory, Access::mutating, &call<&H::reset_memory, &E::reset_memory>},
      {B::kDeleteMemory, Access::mutating, &call<&H::delete_memory, &E::delete_memory>},
  };
  for (const Request& r : kRequests)
    if (r.body == body) return &r;
  return nullptr;
}

Access access_of(wire::Envelope::BodyCase body) {
  const RequestHandler::Request* r = RequestHandler::request_of(body);
  return r != nullptr ? r->access : Access::open;  // what is no request is refused anyway
}

void RequestHandler::send(ConnectionState& c, std::uint64_t request_id, wire::Envelope& answer) const {
  answer.set_request_id(request_id);
  c.outbox->push_response(proto::encode_frame(answer, server_.config.max_frame_bytes));  // FRAME_TOO_LARGE before anything is queued
}

void RequestHandler::error(ConnectionState& c, std::uint64_t request_id, wire::ErrorCode code, std::string_view message) const {
  wire::Envelope e;
  e.mutable_error()->set_code(code);
  const std::string utf8 = as_utf8(message);
  const std::string_view text = clipped(utf8, kMaxErrorMessageBytes);
  e.mutable_error()->set_message(text.size() < utf8.size() ? std::string(text) + "..." : std::string(text));
  send(c, request_id, e);
}

void RequestHandler::send_file(ConnectionState& c, std::uint64_t request_id, const std::string& name, std::shared_ptr<FileSource> source,
                               const std::string& what) const {
  c.outbox->push_file(request_id, name, std::move(source), server_.config.chunk_bytes, server_.config.max_frame_bytes, what);
}

// ---- requests ------------------------------------------------------------------------------------------

void RequestHandler::handle_payload(std::string_view payload, ConnectionState& c) const noexcept {
  wire::Envelope request;
  try {
    request = proto::decode_envelope(payload);
  } catch (const std::exception& e) {  // FrameError(NOT_AN_ENVELOPE): the framing is intact, the connection goes on
    try {
      error(c, 0, wire_code(e), e.what());
    } catch (const std::exception& again) {
      spdlog::error("connection: cannot queue an error: {}", again.what());
    }
    return;
  }
  handle(request, c);
}

void RequestHandler::handle(const wire::Envelope& request, ConnectionState& c) const noexcept {
  const std::uint64_t id = request.request_id();
  try {
    try {
      dispatch(request, c);
    } catch (const std::exception& e) {
      const wire::ErrorCode code = wire_code(e);
      if (code == wire::INTERNAL) spdlog::error("request {} ({}): {}", id, proto::body_name(request), e.what());
      error(c, id, code, e.what());
    } catch (...) {
      spdlog::error("request {} ({}): a failure that is not a std::exception", id, proto::body_name(request));
      error(c, id, wire::INTERNAL, proto::body_name(request) + ": a server fault");
    }
  } catch (const std::exception& e) {  // the Error itself could not be queued (out of memory)
    spdlog::error("request {}: cannot queue its error: {}", id, e.what());
  }
}

void RequestHandler::close(ConnectionState& c) const {
  if (c.outbox) server_.hub.drop(c.outbox.get());
  c.uploads.clear();
}

void RequestHandler::dispatch(const wire::Envelope& request, ConnectionState& c) const {
  using B = wire::Envelope::BodyCase;
  const B body = request.body_case();
  if (body == B::BODY_NOT_SET) throw UnknownMessage("envelope: no message in it (or one this server does not know)");
  const Request* r = request_of(body);
  if (r == nullptr) throw UnknownMessage(proto::body_name(request) + ": a message only a server sends");
  if (body != B::kHello && !c.hello_done) throw HelloRequired(proto::body_name(request) + ": send Hello first");
  const bool needs_token = r->access == Access::mutating || (r->access == Access::read && server_.config.reads_need_token);
  if (needs_token && !c.authenticated) throw Unauthenticated(token_refusal(proto::body_name(request), c.token_given));
  r->handle(*this, request, c);
}

void RequestHandler::hello(std::uint64_t id, const wire::Hello& r, ConnectionState& c) const {
  if (c.hello_done) throw HelloRequired("hello: this connection has already said Hello");
  bool speaks = false;
  for (int v : r.versions()) speaks |= v == proto::kProtocolVersion;
  if (!speaks) {
    c.close_after_answers = true;
    throw VersionMismatch("hello.versions: this server speaks protocol version 1 only");
  }
  c.hello_done = true;
  c.authenticated = server_.token.empty() || same_token(r.token(), server_.token);
  c.token_given = !r.token().empty();
  wire::Envelope e;
  auto* w = e.mutable_welcome();
  w->set_version(proto::kProtocolVersion);
  w->set_server_version(kServerVersion);
  for (const char* capability : {"trials", "streams", "reports", "models", "memories"}) w->add_capabilities(capability);
  for (const auto& capability : server_.hosts.capabilities()) w->add_capabilities(capability);  // sim, robot:ros2
  for (const ConditionSpec& condition : kConditionSpecs) w->add_capabilities("condition:" + std::string(condition.name));
  w->add_capabilities("hot-swap");
  w->set_authenticated(c.authenticated);
  w->set_max_frame_bytes(server_.config.max_frame_bytes);
  w->set_chunk_bytes(server_.config.chunk_bytes);
  send(c, id, e);
}

void RequestHandler::status(std::uint64_t id, ConnectionState& c) const {
  wire::Envelope e;
  auto* s = e.mutable_status();
  const TrialCounts counts = server_.manager.counts();
  s->set_server_version(kServerVersion);
  s->set_uptime_s(std::chrono::duration<double>(Clock::now() - server_.started).count());
  s->set_trials_running(std::uint32_t(counts.running));
  s->set_trials_queued(std::uint32_t(counts.queued));
  s->set_trials_ended(std::uint32_t(server_.manager.ended_count()));
  s->set_workers(std::uint32_t(server_.manager.workers()));
  s->set_queue_capacity(std::uint32_t(server_.manager.queue_capacity()));
  s->set_connections(std::uint32_t(server_.connections.load()));
  s->set_subscriptions(std::uint32_t(server_.hub.subscriptions()));
  s->set_load(double(counts.running) / std::max(1, server_.manager.workers()));
  for (const auto& m : server_.models.list()) fill(*s->add_models(), m, server_.models.tags_of(m.id));
  for (const auto& w : server_.hosts.worlds()) s->add_worlds(w);
  for (const ConditionSpec& condition : kConditionSpecs) s->add_conditions(std::string(condition.name));
  send(c, id, e);
}

void RequestHandler::start_trial(std::uint64_t id, const wire::StartTrial& r, ConnectionState& c) const {
  TrialRequest request;
  explorer::TrialRequest& trial = request.trial;
  trial.world = r.world();
  trial.condition = r.condition();
  trial.seed = r.seed();
  trial.minutes = r.minutes();
  const std::map<std::string, std::string> options(r.options().begin(), r.options().end());  // by name, as the record keeps them
  trial.settings.assign(options.begin(), options.end());
  trial.robot.kind = r.robot().empty() ? std::string(kSimRobot) : r.robot();
  trial.robot.domain_id = r.has_domain() ? int(r.domain()) : -1;
  trial.robot.ros_namespace = r.ros_namespace();
  request.model = r.model();
  request.rooms_yaml = r.rooms_yaml();
  request.memory = r.memory();
  const auto [trial_id, position] = server_.manager.start(request);
  wire::Envelope e;
  e.mutable_trial_started()->set_trial_id(trial_id);
  e.mutable_trial_started()->set_queue_position(std::uint32_t(position));
  send(c, id, e);
}

void RequestHandler::stop_trial(std::uint64_t id, const wire::StopTrial& r, ConnectionState& c) const {
  const std::string state = server_.manager.stop(r.trial_id());
  wire::Envelope e;
  e.mutable_trial_stopping()->set_trial_id(r.trial_id());
  e.mutable_trial_stopping()->set_state(state);
  send(c, id, e);
}

void RequestHandler::list_trials(std::uint64_t id, const wire::ListTrials& r, ConnectionState& c) const {
  wire::Envelope e;
  require(r.limit() <= 100000, "list_trials.limit", "must be at most 100000 (0: 100)");
  e.mutable_trial_list();  // the body, also when the list is empty
  for (const auto& record : server_.manager.list(r.limit() == 0 ? 100 : r.limit())) fill(*e.mutable_trial_list()->add_trials(), record);
  send(c, id, e);
}

void RequestHandler::subscribe(std::uint64_t id, const wire::Subscribe& r, ConnectionState& c) const {
  StreamMask mask = 0;
  for (int s : r.streams()) {
    if (s <= wire::STREAM_UNSPECIFIED || s > wire::MEMORY) throw InvalidArgument("subscribe.streams", "unknown stream " + std::to_string(s));
    mask |= stream_bit(wire::Stream(s));
  }
  if (mask == 0) mask = stream_bit(wire::SSIM) | stream_bit(wire::POSE) | stream_bit(wire::EVENTS);
  const double period = r.map_period_s() == 0.0 ? 2.0 : r.map_period_s();
  require(period >= 0.2 && std::isfinite(period), "subscribe.map_period_s", "must be at least 0.2 s");
  if (!r.trial_id().empty() && !server_.trials.get(r.trial_id())) throw NotFound("subscribe.trial_id", "no trial '" + r.trial_id() + "'");
  if (!r.memory().empty()) {
    require(mask & stream_bit(wire::MEMORY), "subscribe.memory", "names a memory to follow: ask for the MEMORY stream too");
    try {
      server_.memories.get(r.memory());
    } catch (const NotFound& e) {
      throw NotFound("subscribe.memory", e.what());
    }
  }
  const std::uint64_t subscription = server_.hub.reserve_id();
  wire::Envelope e;
  e.mutable_subscribed()->set_subscription_id(subscription);
  send(c, id, e);  // queued before the first event can be
  server_.hub.subscribe(subscription, c.outbox, id, r.trial_id(), mask, period, r.memory());
}

void RequestHandler::unsubscribe(std::uint64_t id, const wire::Unsubscribe& r, ConnectionState& c) const {
  if (!server_.hub.unsubscribe(r.subscription_id(), c.outbox.get()))
    throw NotFound("unsubscribe.subscription_id", "no subscription " + std::to_string(r.subscription_id()) + " on this connection");
  wire::Envelope e;
  e.mutable_unsubscribed()->set_subscription_id(r.subscription_id());
  send(c, id, e);
}

void RequestHandler::get_report(std::uint64_t id, const wire::GetReport& r, ConnectionState& c) const {
  const auto record = server_.manager.get(r.trial_id());
  if (!record) throw NotFound("get_report.trial_id", "no trial '" + r.trial_id() + "'");
  auto report = server_.manager.report(r.trial_id());
  // A recording no longer changes once its trial has ended: it is closed before the trial's end is stored,
  // and a trial a crash cut short (interrupted at the next start) has no writer left. Such a trial, or a
  // failed one, has no report, but what its recording kept is served all the same (§7).
  const bool ended = record->state != "queued" && record->state != "running";
  const bool recorded = record->recording_bytes.has_value();
  if (!report && !(ended && recorded && r.include_recording()))
    throw FailedPrecondition(
        "get_report.trial_id: trial " + r.trial_id() + " has no report (" + record->state + ")" +
        (ended && recorded ? "; its recording is kept: ask with include_recording (vemx report " + r.trial_id() + " --mcap FILE)" : ""));
  if (r.include_recording() && !recorded)
    throw FailedPrecondition("get_report.include_recording: trial " + r.trial_id() + " was not recorded (the setting record was false)");
  std::shared_ptr<FileSource> recording;
  std::string recording_sha256;
  if (r.include_recording()) {
    const std::filesystem::path file = server_.trials.recording_path(r.trial_id());
    try {
      recording = file_on_disk(file);
      recording_sha256 = model_store::sha256_file_hex(file);
    } catch (const std::exception& e) {  // listed a moment ago: gone or unreadable since
      throw Internal("get_report: the recording of trial " + r.trial_id() + " cannot be read: " + e.what());
    }
  }
  wire::Envelope e;
  auto* header = e.mutable_report_header();
  if (report) {
    fill(*header, *record, *report, server_.config.chunk_bytes, r.include_files());
  } else {  // no report to read the summary from: the trial's record, its progress as last stored
    fill(*header->mutable_trial(), *record);
    header->set_sim_time_s(record->sim_time_s);
  }
  if (recording) {
    auto* f = header->add_files();
    f->set_name("recording.mcap");
    f->set_size(recording->size());
    f->set_sha256(recording_sha256);
  }
  send(c, id, e);
  if (report && r.include_files()) {
    send_file(c, id, "report.json", bytes_in_memory(std::make_shared<const std::string>(std::move(report->json))), "get_report");
    send_file(c, id, "map.png", bytes_in_memory(std::make_shared<const std::string>(report->png.begin(), report->png.end())), "get_report");
    if (!report->pgm.empty()) {
      send_file(c, id, "map.pgm", bytes_in_memory(std::make_shared<const std::string>(std::move(report->pgm))), "get_report");
      send_file(c, id, "map.yaml", bytes_in_memory(std::make_shared<const std::string>(std::move(report->yaml))), "get_report");
    }
  }
  if (recording) send_file(c, id, "recording.mcap", std::move(recording), "get_report");
}

void RequestHandler::list_models(std::uint64_t id, ConnectionState& c) const {
  wire::Envelope e;
  e.mutable_model_list();  // the body, also when the list is empty
  for (const auto& m : server_.models.list()) fill(*e.mutable_model_list()->add_models(), m, server_.models.tags_of(m.id));
  send(c, id, e);
}

// ---- uploads: UploadModel opens one, each UploadChunk moves it on, the last one stores it ------------------

void RequestHandler::upload_model(std::uint64_t id, const wire::UploadModel& r, ConnectionState& c) const {
  require(r.size() > 0 && r.size() <= kMaxUploadBytes, "upload_model.size", "must be in [1, 1 GiB]");
  require(r.sha256().size() == 64 && r.sha256().find_first_not_of("0123456789abcdef") == std::string::npos, "upload_model.sha256",
          "must be 64 lowercase hex digits");
  if (c.uploads.size() >= kMaxUploadsPerConnection) throw FailedPrecondition("upload_model: 4 uploads are already open on this connection");
  model_store::Manifest manifest;
  try {
    nlohmann::json json = nlohmann::json::parse(r.manifest_json());
    if (json.is_object() && !json.contains("id")) json["id"] = r.sha256();
    manifest = model_store::manifest_from_json(json, &memory::is_architecture);
  } catch (const std::exception& e) {  // not JSON, or not a manifest
    throw InvalidArgument("upload_model.manifest_json", e.what());
  }
  require(r.tag().empty() || valid_tag(r.tag()), "upload_model.tag", kTagRule);
  if (const auto role = roles().find(r.tag()); role != roles().end() && role->second != manifest.architecture)
    throw IncompatibleModel("upload_model.tag", r.tag() + " needs a " + role->second + " model, this is a " + manifest.architecture);
  // The server's open uploads together: reserved here, given back when the upload ends either way.
  const std::uint64_t bound = server_.config.max_upload_spool_bytes;
  std::uint64_t open = server_.upload_spool_bytes.load();
  do {
    if (r.size() > bound || open > bound - r.size())
      throw FailedPrecondition("upload_model.size: " + std::to_string(r.size()) + " more bytes would take the server's open uploads (" +
                               std::to_string(open) + " bytes) past max_upload_spool_bytes (" + std::to_string(bound) + ")");
  } while (!server_.upload_spool_bytes.compare_exchange_weak(open, open + r.size()));
  auto u = std::make_unique<Upload>(server_.uploads_dir / (std::to_string(server_.next_spool++) + ".part"), server_.upload_spool_bytes, r.size());
  if (!u->out) throw Internal("upload: cannot create a spool file in " + server_.uploads_dir.string());
  u->manifest = std::move(manifest);
  u->size = r.size();
  u->sha256 = r.sha256();
  u->tag = r.tag();
  const std::uint64_t upload_id = c.next_upload++;
  c.uploads[upload_id] = std::move(u);
  wire::Envelope e;
  e.mutable_upload_ready()->set_upload_id(upload_id);
  e.mutable_upload_ready()->set_chunk_bytes(server_.config.chunk_bytes);
  send(c, id, e);
}

void RequestHandler::upload_chunk(std::uint64_t id, const wire::UploadChunk& r, ConnectionState& c) const {
  const auto it = c.uploads.find(r.upload_id());
  if (it == c.uploads.end()) throw NotFound("upload_chunk.upload_id", "no upload " + std::to_string(r.upload_id()) + " open on this connection");
  Upload& u = *it->second;
  // Any refusal but NOT_FOUND discards the upload (and its spool file).
  auto refuse = [&](auto failure) {
    c.uploads.erase(it);
    throw failure;
  };
  if (r.offset() != u.received)
    refuse(InvalidArgument("upload_chunk.offset", std::to_string(r.offset()) + ", expected " + std::to_string(u.received)));
  if (u.received + r.data().size() > u.size) refuse(InvalidArgument("upload_chunk.data", "more bytes than upload_model.size"));
  u.out.write(r.data().data(), std::streamsize(r.data().size()));
  if (!u.out) refuse(Internal("upload: cannot write its spool file " + u.spool.string() + " (disk full?)"));
  u.hasher.update(r.data().data(), r.data().size());
  u.received += r.data().size();
  if (!r.last()) return;  // chunks are not acknowledged
  if (u.received != u.size) refuse(InvalidArgument("upload_chunk.last", std::to_string(u.received) + " bytes of " + std::to_string(u.size)));
  const std::string digest = u.hasher.hex_digest();
  if (digest != u.sha256) refuse(ChecksumMismatch("upload: the bytes hash to " + digest + ", not the declared sha256"));
  u.out.close();
  if (!u.out) refuse(Internal("upload: cannot write its spool file " + u.spool.string() + " (disk full?)"));
  // Verified on disk; read back once, now, for the model check and the store (the store keeps its own copy).
  std::vector<char> weights(u.size);
  {
    std::ifstream in(u.spool, std::ios::binary);
    in.read(weights.data(), std::streamsize(weights.size()));
    if (std::uint64_t(in.gcount()) != u.size) refuse(Internal("upload: cannot read back its spool file " + u.spool.string()));
  }
  try {
    memory::novelty_models().check(u.manifest.architecture, u.manifest.hyperparameters, weights);
  } catch (const std::exception& e) {  // a shape mismatch, or an archive torch cannot read at all
    refuse(IncompatibleModel("upload", e.what()));
  }
  const std::unique_ptr<Upload> done = std::move(it->second);
  c.uploads.erase(it);
  std::string model_id;
  try {
    model_id = server_.models.put(weights, done->manifest);
    if (!done->tag.empty()) server_.models.tag(model_id, done->tag);
  } catch (const model_store::StorageFault& e) {  // the upload was valid: the store failed to keep it
    throw Internal(std::string("upload: ") + e.what());
  }
  spdlog::info("model {} stored ({}{})", model_id.substr(0, 12), done->manifest.architecture, done->tag.empty() ? "" : ", tagged " + done->tag);
  wire::Envelope e;
  fill(*e.mutable_model_stored()->mutable_model(), server_.models.manifest(model_id), server_.models.tags_of(model_id));
  send(c, id, e);
}

// ---- models --------------------------------------------------------------------------------------------

model_store::Manifest RequestHandler::find_model(const std::string& field, const std::string& reference) const {
  try {
    return server_.models.manifest(reference);
  } catch (const model_store::StoreError& e) {  // an unknown or ambiguous reference
    throw NotFound(field, e.what());
  }
}

void RequestHandler::download_model(std::uint64_t id, const wire::DownloadModel& r, ConnectionState& c) const {
  const model_store::Manifest m = find_model("download_model.model", r.model());
  std::shared_ptr<FileSource> weights;  // streamed from the store's file as the socket drains (§7)
  try {
    weights = file_on_disk(server_.models.verified_weights_file(m.id));
  } catch (const std::runtime_error& e) {  // a stored file that no longer matches its hash, or is gone
    throw Internal(std::string("download_model: ") + e.what());
  }
  wire::Envelope e;
  fill(*e.mutable_model_header()->mutable_model(), m, server_.models.tags_of(m.id));
  e.mutable_model_header()->set_size(weights->size());
  send(c, id, e);
  send_file(c, id, m.id + ".pt", std::move(weights), "download_model");
}

void RequestHandler::tag_model(std::uint64_t id, const wire::TagModel& r, ConnectionState& c) const {
  const model_store::Manifest m = find_model("tag_model.model", r.model());
  require(valid_tag(r.tag()), "tag_model.tag", kTagRule);
  if (const auto role = roles().find(r.tag()); role != roles().end() && role->second != m.architecture)
    throw IncompatibleModel("tag_model.tag", r.tag() + " needs a " + role->second + " model, this is a " + m.architecture);
  server_.models.tag(m.id, r.tag());
  wire::Envelope e;
  fill(*e.mutable_model_tagged()->mutable_model(), m, server_.models.tags_of(m.id));
  send(c, id, e);
}

void RequestHandler::swap_model(std::uint64_t id, const wire::SwapModel& r, ConnectionState& c) const {
  const model_store::Manifest m = find_model("swap_model.model", r.model());
  wire::Envelope e;
  auto* s = e.mutable_model_swapped();
  s->set_model_id(m.id);
  if (!r.trial_id().empty()) {
    server_.manager.swap_model(r.trial_id(), m.id);
    s->set_trial_id(r.trial_id());
  } else {
    const auto role = roles().find(r.role());
    if (role == roles().end()) throw InvalidArgument("swap_model.role", "'" + r.role() + "' is not a role (" + role_list() + ")");
    if (role->second != m.architecture)
      throw IncompatibleModel("swap_model.model", r.role() + " needs a " + role->second + " model, this is a " + m.architecture);
    server_.models.tag(m.id, r.role());
    s->set_role(r.role());
  }
  send(c, id, e);
}

// ---- memories (PROTOCOL.md §5.7) --------------------------------------------------------------------------

namespace {
/// A registry failure with its field named as the request's ("name" -> "create_memory.name").
template <class Body>
auto with_field_prefix(const std::string& prefix, Body&& body) {
  try {
    return body();
  } catch (const IncompatibleModel& e) {
    throw IncompatibleModel(prefix + e.field(), e.reason());
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(prefix + e.field(), e.reason());
  } catch (const NotFound& e) {
    throw NotFound(prefix + e.field(), e.reason());
  } catch (const FailedPrecondition& e) {
    throw FailedPrecondition(prefix + e.what());
  } catch (const AlreadyExists& e) {
    throw AlreadyExists(prefix + e.what());
  }
}
}  // namespace

void RequestHandler::create_memory(std::uint64_t id, const wire::CreateMemory& r, ConnectionState& c) const {
  const MemoryInfo info = with_field_prefix("create_memory.", [&] { return server_.memories.create(r.name(), r.from()); });
  wire::Envelope e;
  fill(*e.mutable_memory_created()->mutable_memory(), info);
  send(c, id, e);
}

void RequestHandler::list_memories(std::uint64_t id, ConnectionState& c) const {
  wire::Envelope e;
  auto* list = e.mutable_memory_list();
  for (const MemoryInfo& info : server_.memories.list()) fill(*list->add_memories(), info);
  send(c, id, e);
}

void RequestHandler::memory_history(std::uint64_t id, const wire::GetMemoryHistory& r, ConnectionState& c) const {
  const std::vector<MemoryVersion> versions = with_field_prefix("get_memory_history.", [&] { return server_.memories.history(r.name()); });
  wire::Envelope e;
  auto* h = e.mutable_memory_history();
  h->set_name(r.name());
  for (const MemoryVersion& v : versions) fill(*h->add_versions(), v);
  send(c, id, e);
}

void RequestHandler::snapshot_memory(std::uint64_t id, const wire::SnapshotMemory& r, ConnectionState& c) const {
  require(valid_tag(r.tag()), "snapshot_memory.tag", kTagRule);
  if (roles().count(r.tag())) throw InvalidArgument("snapshot_memory.tag", r.tag() + " is a role; point it with SwapModel");
  const MemoryVersion v = with_field_prefix("snapshot_memory.", [&] { return server_.memories.snapshot(r.name(), r.tag()); });
  wire::Envelope e;
  fill(*e.mutable_memory_snapshotted()->mutable_version(), v);
  e.mutable_memory_snapshotted()->set_tag(r.tag());
  send(c, id, e);
}

void RequestHandler::reset_memory(std::uint64_t id, const wire::ResetMemory& r, ConnectionState& c) const {
  const MemoryVersion v = with_field_prefix("reset_memory.", [&] { return server_.memories.reset(r.name(), r.to()); });
  wire::Envelope e;
  fill(*e.mutable_memory_reset()->mutable_version(), v);
  send(c, id, e);
}

void RequestHandler::delete_memory(std::uint64_t id, const wire::DeleteMemory& r, ConnectionState& c) const {
  with_field_prefix("delete_memory.", [&] { server_.memories.remove(r.name()); });
  wire::Envelope e;
  e.mutable_memory_deleted()->set_name(r.name());
  send(c, id, e);
}

}  // namespace vemx::server
