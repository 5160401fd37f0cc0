#pragma once
// The protocol's requests apart from any socket. RequestHandler takes one request (an Envelope, or a frame's
// payload) and the state of the connection it came on, and queues every answer to it in that connection's
// Outbox before it returns; a refused request is one Error whose code wire_code() gives (errors.hpp). The
// Asio sessions of vemx-server (server/src/session.cpp) bring the framing, the writer and the coroutines;
// tests and fuzzers call the handler directly, with no socket.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "vemx.pb.h"
#include "vemx/explorer/robot_host.hpp"
#include "vemx/model_store/sha256.hpp"
#include "vemx/model_store/store.hpp"
#include "vemx/server/config.hpp"
#include "vemx/server/data_lock.hpp"
#include "vemx/server/memory_registry.hpp"
#include "vemx/server/stream_hub.hpp"
#include "vemx/server/trial_manager.hpp"
#include "vemx/server/trial_store.hpp"

namespace vemx::server {

/// What every connection of a server shares.
struct ServerState {
  /// Validates the config, reads the token file, opens the data directory (trials.sqlite, the model store),
  /// marks the trials a crash left unfinished, stores and tags the shipped checkpoints, and starts the trial
  /// workers. Trials run on the robots of config.robots (the simulator's shipped worlds and those of its worlds
  /// folder, a ROS 2 robot), `host` (a test's) replacing the host of its kind. Throws ConfigError (a bad field,
  /// an unreadable token file, a world file refused), DataDirInUse (another server holds the data directory)
  /// or std::runtime_error.
  explicit ServerState(ServerConfig config, std::unique_ptr<explorer::RobotHost> host = nullptr);

  const ServerConfig config;
  const std::string token;  ///< empty: the server has none, and every operation is allowed
  /// DATA/vemx-server.lock: taken before anything in the data directory is opened, so that a second server
  /// on the same directory refuses to start (DataDirInUse) instead of marking this one's trials interrupted.
  DataDirLock data_lock;
  TrialStore trials;
  model_store::ModelStore models;
  MemoryRegistry memories;  ///< DATA/memories.sqlite: the named memories trials attach to
  StreamHub hub;
  const explorer::RobotHosts hosts;  ///< what trials run on; they say which worlds and capabilities
  TrialManager manager;
  const std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();
  std::atomic<int> connections{0};               ///< open connections, counted by whoever opens them (Status reports it)
  std::atomic<int> connections_before_hello{0};  ///< of those, the ones that have not said Hello yet
  /// DATA/uploads: the spool files of open uploads (emptied at start-up: a crash's leftovers)
  const std::filesystem::path uploads_dir;
  std::atomic<std::uint64_t> next_spool{1};
  /// The declared sizes of the open uploads, together; at most config.max_upload_spool_bytes.
  std::atomic<std::uint64_t> upload_spool_bytes{0};

 private:
  int seed_default_models();
};

/// An upload in progress on one connection (PROTOCOL.md §8). Its bytes go to a spool file under the data
/// directory as they arrive, hashed on the way, so that open uploads hold disk, not memory; the file goes
/// with the upload.
struct Upload {
  /// Holds `reserved` bytes of `spool_bytes` (the server's open uploads' sizes) until destroyed.
  Upload(const std::filesystem::path& spool_file, std::atomic<std::uint64_t>& spool_bytes, std::uint64_t reserved);
  ~Upload();
  Upload(const Upload&) = delete;
  Upload& operator=(const Upload&) = delete;

  std::uint64_t size = 0;      ///< as declared
  std::uint64_t received = 0;  ///< bytes spooled so far
  std::string sha256;
  model_store::Manifest manifest;
  std::string tag;
  const std::filesystem::path spool;
  std::ofstream out;
  model_store::Sha256 hasher;

 private:
  std::atomic<std::uint64_t>& spool_bytes_;
  const std::uint64_t reserved_;
};

/// One connection as the protocol sees it. Its subscriptions are kept by the stream hub under its outbox.
struct ConnectionState {
  explicit ConnectionState(std::shared_ptr<Outbox> out = nullptr) : outbox(std::move(out)) {}

  std::shared_ptr<Outbox> outbox;  ///< where its answers and its telemetry are queued
  bool hello_done = false;
  bool authenticated = false;  ///< the operations that need the token are allowed (§4)
  bool token_given = false;    ///< Hello carried a token (right or wrong): what a refusal says
  /// A closing error has been queued (VERSION_MISMATCH): read no more, close once everything is written.
  bool close_after_answers = false;
  std::map<std::uint64_t, std::unique_ptr<Upload>> uploads;  ///< by upload id
  std::uint64_t next_upload = 1;
};

/// Which requests need the token (PROTOCOL.md §4): `mutating` always (when the server has one), `read` only
/// with `reads_need_token`, `open` never (Hello, Unsubscribe, and bodies that are refused anyway).
enum class Access { open, read, mutating };

class RequestHandler {
 public:
  static constexpr std::uint64_t kMaxUploadBytes = 1ull << 30;
  static constexpr std::size_t kMaxUploadsPerConnection = 4;
  /// An error message is cut to this many bytes (a value it quotes can be as long as a frame).
  static constexpr std::size_t kMaxErrorMessageBytes = 1024;

  explicit RequestHandler(ServerState& server) : server_(server) {}
  ServerState& server() const { return server_; }

  /// One frame's payload: NOT_AN_ENVELOPE (request id 0) when it does not parse, else handle(). Never throws.
  void handle_payload(std::string_view payload, ConnectionState& connection) const noexcept;
  /// Queues every answer to `request` in `connection.outbox`'s response lane (a refusal: one Error with the
  /// request's id, after whatever answers were queued before it) and updates `connection`. Never throws.
  void handle(const wire::Envelope& request, ConnectionState& connection) const noexcept;
  /// The connection is gone: its subscriptions end and its uploads are discarded.
  void close(ConnectionState& connection) const;
  /// Queues an Error (its message cut to kMaxErrorMessageBytes).
  void error(ConnectionState& connection, std::uint64_t request_id, wire::ErrorCode code, std::string_view message) const;

 private:
  /// One request a client may send: its Envelope body, its access and its handler (the request table,
  /// request_handler.cpp: the one list that dispatch() and access_of() read).
  struct Request {
    wire::Envelope::BodyCase body;
    Access access;
    void (*handle)(const RequestHandler& handler, const wire::Envelope& request, ConnectionState& c);
  };
  /// The request table's row of `body`, or nullptr for a body no client may send (an answer, telemetry).
  static const Request* request_of(wire::Envelope::BodyCase body);
  friend Access access_of(wire::Envelope::BodyCase body);

  void dispatch(const wire::Envelope& request, ConnectionState& c) const;
  void send(ConnectionState& c, std::uint64_t request_id, wire::Envelope& answer) const;
  /// A file answer's FileChunks, framed as the connection's writer takes them (Outbox::push_file).
  void send_file(ConnectionState& c, std::uint64_t request_id, const std::string& name, std::shared_ptr<FileSource> source,
                 const std::string& what) const;
  model_store::Manifest find_model(const std::string& field, const std::string& reference) const;

  void hello(std::uint64_t id, const wire::Hello& r, ConnectionState& c) const;
  void status(std::uint64_t id, ConnectionState& c) const;
  void start_trial(std::uint64_t id, const wire::StartTrial& r, ConnectionState& c) const;
  void stop_trial(std::uint64_t id, const wire::StopTrial& r, ConnectionState& c) const;
  void list_trials(std::uint64_t id, const wire::ListTrials& r, ConnectionState& c) const;
  void subscribe(std::uint64_t id, const wire::Subscribe& r, ConnectionState& c) const;
  void unsubscribe(std::uint64_t id, const wire::Unsubscribe& r, ConnectionState& c) const;
  void get_report(std::uint64_t id, const wire::GetReport& r, ConnectionState& c) const;
  void list_models(std::uint64_t id, ConnectionState& c) const;
  void upload_model(std::uint64_t id, const wire::UploadModel& r, ConnectionState& c) const;
  void upload_chunk(std::uint64_t id, const wire::UploadChunk& r, ConnectionState& c) const;
  void download_model(std::uint64_t id, const wire::DownloadModel& r, ConnectionState& c) const;
  void tag_model(std::uint64_t id, const wire::TagModel& r, ConnectionState& c) const;
  void swap_model(std::uint64_t id, const wire::SwapModel& r, ConnectionState& c) const;
  void create_memory(std::uint64_t id, const wire::CreateMemory& r, ConnectionState& c) const;
  void list_memories(std::uint64_t id, ConnectionState& c) const;
  void memory_history(std::uint64_t id, const wire::GetMemoryHistory& r, ConnectionState& c) const;
  void snapshot_memory(std::uint64_t id, const wire::SnapshotMemory& r, ConnectionState& c) const;
  void reset_memory(std::uint64_t id, const wire::ResetMemory& r, ConnectionState& c) const;
  void delete_memory(std::uint64_t id, const wire::DeleteMemory& r, ConnectionState& c) const;

  ServerState& server_;
};

/// A body's access, from the request table (open for a body that is no request).
Access access_of(wire::Envelope::BodyCase body);

}  // namespace vemx::server
