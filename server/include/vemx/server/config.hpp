#pragma once
// Every tunable of vemx-server, with its default. A YAML file sets any of them (`vemx-server --print-config`
// writes the whole file with the defaults); flags override the file.

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "vemx/common/robot_kinds.hpp"
#include "vemx/explorer/trial.hpp"
#include "vemx/fields/fields.hpp"
#include "vemx/ros2_backend/config.hpp"

namespace vemx::server {

/// Where the shipped default checkpoints are (the build's model_store/defaults).
std::filesystem::path shipped_models_dir();

struct ServerConfig {
  std::string listen_host = "127.0.0.1";         ///< loopback unless asked otherwise
  int listen_port = 7878;                        ///< 0 picks a free port (tests)
  std::filesystem::path data_dir = "vemx-data";  ///< trials.sqlite, reports and the model store
  std::filesystem::path token_file;              ///< first line is the token; empty: no token. Must not be readable by other users
  std::filesystem::path tls_cert_file;           ///< PEM certificate chain; with tls_key_file the port speaks TLS only
  std::filesystem::path tls_key_file;            ///< PEM private key of the certificate; must not be readable by other users
  bool insecure = false;                         ///< allows a non-loopback address without TLS (a token is still needed)
  /// World files trials may name beside the shipped worlds: each NAME.yaml is world NAME, read and validated
  /// at start. Empty: DATA/worlds (created when missing).
  std::filesystem::path worlds_dir;
  std::filesystem::path default_models_dir =
      shipped_models_dir();                   ///< NAME.pt + NAME.pt.json, stored and tagged NAME at start-up when the tag is free
  int workers = 0;                            ///< trial worker threads; 0 means one per core
  int io_threads = 2;                         ///< threads serving the sockets
  int queue_capacity = 64;                    ///< trials waiting for a worker before StartTrial is refused
  std::uint32_t max_frame_bytes = 16u << 20;  ///< largest frame either side may send
  std::uint32_t chunk_bytes = 1u << 20;       ///< file chunks sent by the server
  int subscriber_queue = 1024;                ///< telemetry messages queued per connection; then the oldest are dropped
  /// Answer bytes a connection may have unwritten (files included) before its next request is read: a
  /// client that pipelines downloads and never reads holds this much of the server, not all of them.
  std::uint64_t max_outstanding_answer_bytes = 32u << 20;
  /// Bytes all open uploads of the server may declare together: their spool files are bounded on disk.
  std::uint64_t max_upload_spool_bytes = 4ull << 30;
  bool reads_need_token = false;          ///< whether read-only operations need the token too
  int max_connections = 256;              ///< open connections; one more is closed at once
  int max_connections_before_hello = 32;  ///< of those, how many may not have said Hello yet
  double hello_timeout_s = 10.0;          ///< a connection without Hello (and TLS handshake) this long is closed (HELLO_REQUIRED)
  /// A connection with no byte in either direction this long is closed (IDLE_TIMEOUT); 0: never. An hour,
  /// so that a watch of a trial queued behind others is not cut; clients that wait longer send StatusRequest.
  double idle_timeout_s = 3600.0;
  double default_minutes = 12.0;     ///< a trial's robot time when StartTrial leaves it 0 (the paper's 12)
  double max_minutes = 24.0 * 60.0;  ///< longest trial accepted
  explorer::TrialConfig trial;       ///< defaults of every trial (StartTrial options override them)
  /// The robots this server may drive, of vemx::kRobotKinds: sim (the simulator) and ros2 (a real robot over
  /// ROS 2 DDS). A server moves a real robot only where its config says so.
  std::vector<std::string> robots = {std::string(kSimRobot)};
  /// A ros2 robot's settings, the YAML's `robot:` section (StartTrial options "robot.NAME" override them).
  ros2::Ros2Config ros2_robot;

  /// The plain fields, each once, in the order --print-config writes them: their YAML keys, valid ranges and
  /// the comments --print-config gives them (empty: none). Reading the YAML, validate() and to_yaml() are
  /// derived from it. Not in it: `listen` (host and port in one "HOST:PORT"), `trial` (its own settings, with
  /// default_minutes as trial.minutes), `robots` (a list) and `robot` (ros2_robot's settings); the rules
  /// between fields are in validate(). The units are left out: the names say them, and the messages name none.
  static constexpr auto fields() {
    using S = ServerConfig;
    using namespace vemx::fields;
    return std::tuple{
        path("data", &S::data_dir, ""),
        path("token_file", &S::token_file, "private (chmod 600); a non-loopback listen needs one"),
        path("tls_cert_file", &S::tls_cert_file, "with tls_key_file: the port speaks TLS only"),
        path("tls_key_file", &S::tls_key_file, ""),
        flag("insecure", &S::insecure, "true: a non-loopback listen without TLS is allowed"),
        path("worlds_dir", &S::worlds_dir, "world files (NAME.yaml: world NAME) beside the shipped worlds; empty: DATA/worlds"),
        path("default_models", &S::default_models_dir, ""),
        number("workers", &S::workers, "", closed(0, 256).with_note("0: one per core"), "0: one per core"),
        number("io_threads", &S::io_threads, "", closed(1, 64), ""),
        number("queue_capacity", &S::queue_capacity, "", closed(0, 100000).shown_as("[0, 100000]"), ""),
        number("max_frame_bytes", &S::max_frame_bytes, "", closed(4096, 1u << 30).shown_as("[4096, 1 GiB]"), ""),
        number("chunk_bytes", &S::chunk_bytes, "", at_least(1024).said_as("must be at least 1024 and leave 1 KiB of a frame"), ""),
        number("subscriber_queue", &S::subscriber_queue, "", closed(1, 1000000).shown_as("[1, 1000000]"), ""),
        number("max_outstanding_answer_bytes", &S::max_outstanding_answer_bytes, "", closed(1u << 20, 1ull << 34).shown_as("[1 MiB, 16 GiB]"),
               "unwritten answer bytes before a connection's next request is read"),
        number("max_upload_spool_bytes", &S::max_upload_spool_bytes, "", closed(1u << 20, 1ull << 40).shown_as("[1 MiB, 1 TiB]"),
               "the sizes of all open uploads together"),
        flag("reads_need_token", &S::reads_need_token, ""),
        number("max_connections", &S::max_connections, "", closed(1, 100000).shown_as("[1, 100000]"), "one more is closed at once"),
        number("max_connections_before_hello", &S::max_connections_before_hello, "", at_least(1).shown_as("[1, max_connections]"), ""),
        number("hello_timeout_s", &S::hello_timeout_s, "", closed(0.05, 3600), "without Hello this long: closed with HELLO_REQUIRED"),
        number("idle_timeout_s", &S::idle_timeout_s, "", closed(1, 7 * 24 * 3600).or_value(0).said_as("must be 0 (never) or in [1, one week]"),
               "nothing either way this long: closed with IDLE_TIMEOUT; 0: never"),
        number("max_minutes", &S::max_minutes, "", open_closed(0, 7 * 24 * 60).shown_as("(0, one week]"), ""),
    };
  }
};

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads a YAML config over the defaults. Throws ConfigError "FILE: FIELD: reason" for an unknown field, a
/// wrong type or a value out of range.
ServerConfig load_server_config(const std::filesystem::path& file);
/// "HOST:PORT" into the config; throws ConfigError naming `field` on a malformed address.
void set_listen(ServerConfig& config, const std::string& address, const std::string& field = "listen");
/// Range checks of every field (ConfigError naming the field): those of fields(), then the rules between
/// fields, the robots, the robot's and the trial's settings.
void validate(const ServerConfig& config);
/// Whether the server's port speaks TLS (both files given).
inline bool uses_tls(const ServerConfig& config) { return !config.tls_cert_file.empty(); }
/// Throws ConfigError naming `field` when `file` can be read or written by users other than its owner: a
/// secret (the token, the TLS key) must be private ("chmod 600 FILE" fixes it).
void require_private_file(const std::filesystem::path& file, const std::string& field);
/// The whole config as YAML, every tunable with its value.
std::string to_yaml(const ServerConfig& config);
/// The worlds folder: worlds_dir, or DATA/worlds when it is empty.
std::filesystem::path resolved_worlds_dir(const ServerConfig& config);
/// Workers after resolving 0 to the number of cores.
int resolved_workers(const ServerConfig& config);

}  // namespace vemx::server
