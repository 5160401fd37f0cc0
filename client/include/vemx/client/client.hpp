#pragma once
// The C++ client of vemx-server: one connection, asynchronous underneath (its own I/O thread), with
// futures for answers, a callback for stream events, and blocking helpers for each operation.

#include <chrono>
#include <cstdint>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vemx.pb.h"

namespace vemx::client {

/// The server answered with an Error.
class RemoteError : public std::runtime_error {
 public:
  RemoteError(wire::ErrorCode code, const std::string& message);
  wire::ErrorCode code() const { return code_; }

 private:
  wire::ErrorCode code_;
};

/// Connecting failed, the connection broke, or an answer did not come in time.
class ConnectionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Endpoint {
  std::string host = "127.0.0.1";
  std::uint16_t port = 7878;
};
/// "HOST:PORT" ("[::1]:7878" for IPv6); throws std::invalid_argument.
Endpoint parse_endpoint(const std::string& text);

/// TLS to a server started with --tls-cert: the server's certificate must chain to `ca_file` (or, when it is
/// empty, to the system's trusted CAs) and name the endpoint's host (DNS name or IP address).
struct Tls {
  bool enabled = false;
  std::string ca_file;  ///< PEM file of the CA certificates to trust; empty: the system's
};

/// A memory's version as JSON, its fields by their protocol names (held_out_ssim null when not measured):
/// what `vemx --json memory history` prints and an experiment's summary lists.
nlohmann::json to_json(const wire::MemoryVersion& version);

struct ReportFiles {
  wire::ReportHeader header;
  std::map<std::string, std::string> files;  ///< name -> bytes, each of the size the header announced
};

class Client {
 public:
  using Timeout = std::chrono::milliseconds;
  /// Connects (then the TLS handshake, with `tls`) and says Hello. Throws ConnectionError (also for a TLS
  /// handshake that fails, or a plain connection to a TLS port: TLS_REQUIRED), or RemoteError when the server
  /// refuses the Hello.
  static std::unique_ptr<Client> connect(const Endpoint& endpoint, const std::string& token = "", Timeout timeout = Timeout(10000),
                                         const Tls& tls = {});
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  const wire::Welcome& welcome() const;

  /// Sends a request (its request_id is set here); the future holds its answer, or RemoteError /
  /// ConnectionError.
  std::future<wire::Envelope> request(wire::Envelope request);
  /// For answers in several messages (a report's files, a download): `on_message` sees each message
  /// answering the request, on the client's thread, until it returns true.
  std::future<void> request_stream(wire::Envelope request, std::function<bool(const wire::Envelope&)> on_message);
  /// Sends without waiting for an answer (upload chunks); returns the request id. A refusal arrives as the
  /// Error of that id and fails every later request of the upload.
  std::uint64_t send(wire::Envelope envelope);
  /// Receives every stream event, on the client's thread (set it before subscribing). Replacing it (or
  /// clearing it with nullptr) waits for a call in progress, so what the old handler refers to may go after.
  void on_event(std::function<void(const wire::TrialEvent&)> handler);
  /// Called once, on the client's thread, when the connection is lost (the server closed it, died, or sent
  /// what cannot be read), with why; at once, on the caller's thread, when it is lost already. Not called
  /// when this Client is destroyed. Replacing or clearing it waits for a call in progress, as on_event does.
  /// A lost connection fails every waiting request with ConnectionError; this is for those waiting on a
  /// stream (a trial's events), which has no request to fail.
  void on_disconnect(std::function<void(const std::string& why)> handler);
  bool connected() const;
  /// Why the connection ended; empty while it is up.
  std::string failure() const;

  // Blocking helpers: each throws RemoteError or ConnectionError.
  wire::Envelope call(wire::Envelope request, Timeout timeout = Timeout(60000));
  wire::Status status();
  wire::TrialStarted start_trial(const wire::StartTrial& start);
  wire::TrialStopping stop_trial(const std::string& trial_id);
  std::vector<wire::TrialInfo> list_trials(std::uint32_t limit = 0);
  std::uint64_t subscribe(const std::string& trial_id, const std::vector<wire::Stream>& streams, double map_period_s = 0.0);
  /// The MEMORY stream: a memory's new versions (empty: every memory's).
  std::uint64_t subscribe_memory(const std::string& memory);
  void unsubscribe(std::uint64_t subscription_id);
  /// With include_recording, also the trial's MCAP recording ("recording.mcap"; FAILED_PRECONDITION without one).
  /// Every file is checked against the sha256 the header announces (ConnectionError when it differs).
  ReportFiles get_report(const std::string& trial_id, bool include_files, Timeout timeout = Timeout(120000), bool include_recording = false);
  std::vector<wire::ModelInfo> list_models();
  /// Uploads weights with their manifest (JSON text, as vemx-train writes it: its `id` is the weights'
  /// sha256, which the server checks); returns the stored model.
  wire::ModelInfo upload_model(const std::string& weights, const std::string& manifest_json, const std::string& tag = "",
                               Timeout timeout = Timeout(300000));
  /// The weights of a model (by tag or id) and its description.
  std::pair<wire::ModelInfo, std::string> download_model(const std::string& model, Timeout timeout = Timeout(300000));
  wire::ModelInfo tag_model(const std::string& model, const std::string& tag);
  wire::ModelSwapped swap_model(const std::string& model, const std::string& role, const std::string& trial_id);
  // The server's memories (PROTOCOL.md §5.7).
  wire::MemoryInfo create_memory(const std::string& name, const std::string& from);
  std::vector<wire::MemoryInfo> list_memories();
  wire::MemoryHistory memory_history(const std::string& name);
  wire::MemoryVersion snapshot_memory(const std::string& name, const std::string& tag);
  wire::MemoryVersion reset_memory(const std::string& name, const std::string& to);
  void delete_memory(const std::string& name);

 private:
  struct Impl;
  explicit Client(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace vemx::client
