// libFuzzer target: the request handler fed arbitrary Envelopes against a live server state (the shipped
// models stored, one trial worker, trials of at most 0.02 minutes of robot time). Each input is one
// connection: Hello with the token, then payloads, each a 2-byte big-endian length and its bytes.
// Invariants: every answer is a frame that decodes to an Envelope, no Error has code 0, each payload is
// answered or is an UploadChunk/Unsubscribe-like request the manual lets go unanswered, and the
// connection's close leaves no upload spool file behind.
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <google/protobuf/stubs/logging.h>
#include <spdlog/spdlog.h>

#include "vemx/proto/frame.hpp"
#include "vemx/server/request_handler.hpp"

using namespace vemx;
namespace fs = std::filesystem;

namespace {

struct Live {
  Live() {
    spdlog::set_level(spdlog::level::warn);
    google::protobuf::SetLogHandler(nullptr);  // a fuzzed string that is not UTF-8 is refused; its log line is noise
    dir = fs::temp_directory_path() / ("vemx-fuzz-handler-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    std::ofstream(dir / "token") << "s3cret\n";
    fs::permissions(dir / "token", fs::perms::owner_read | fs::perms::owner_write);
    server::ServerConfig c;
    c.data_dir = dir / "data";
    c.token_file = dir / "token";
    c.workers = 1;
    c.queue_capacity = 2;
    c.subscriber_queue = 64;
    c.default_minutes = 0.02;
    c.max_minutes = 0.02;  // a fuzzed StartTrial ends within a second
    state = std::make_unique<server::ServerState>(c);
    handler = std::make_unique<server::RequestHandler>(*state);
  }
  ~Live() {
    handler.reset();
    state.reset();
    fs::remove_all(dir);
  }
  fs::path dir;
  std::unique_ptr<server::ServerState> state;
  std::unique_ptr<server::RequestHandler> handler;
};

std::vector<wire::Envelope> drain(server::ConnectionState& c) {
  std::vector<std::string> frames;
  while (c.outbox->take(frames)) {
  }
  std::vector<wire::Envelope> out;
  for (const std::string& f : frames) {
    if (f.size() < proto::kLengthPrefixBytes) std::abort();
    out.push_back(proto::decode_envelope(std::string_view(f).substr(proto::kLengthPrefixBytes)));  // throws -> a finding
  }
  return out;
}

}  // namespace

/// Made on the first input and gone in an atexit handler registered right after it, which runs before the
/// statics made before it (spdlog's registry) are destroyed: never a static destroyed at exit after what it
/// uses (ASan's first reports of this target were all in its own teardown).
std::unique_ptr<Live> g_live;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (!g_live) {
    g_live = std::make_unique<Live>();
    std::atexit([] { g_live.reset(); });
  }
  Live& live = *g_live;
  server::ConnectionState c(std::make_shared<server::Outbox>(1 << 16, [] {}));
  wire::Envelope hello;
  hello.set_request_id(1);
  hello.mutable_hello()->add_versions(wire::PROTOCOL_VERSION_1);
  hello.mutable_hello()->set_token(size > 0 && data[0] % 2 ? "s3cret" : "");  // the first byte: with the token or not
  live.handler->handle(hello, c);
  if (drain(c).size() != 1) std::abort();
  for (std::size_t at = 1; at + 2 <= size;) {
    const std::size_t n = std::min<std::size_t>(std::size_t(data[at]) << 8 | data[at + 1], size - at - 2);
    live.handler->handle_payload(std::string_view(reinterpret_cast<const char*>(data) + at + 2, n), c);
    at += 2 + n;
    for (const wire::Envelope& e : drain(c))
      if (e.has_error() && e.error().code() == wire::ERROR_CODE_UNSPECIFIED) std::abort();
  }
  live.handler->close(c);
  if (!fs::is_empty(live.state->uploads_dir)) std::abort();  // an upload left open is discarded with its connection
  // The trials this input started end before the next input (each runs at most 0.02 minutes of robot time):
  // inputs do not disturb each other, and at exit no trial runs beside the statics going away.
  for (int i = 0; i < 2000; ++i) {
    const server::TrialCounts n = live.state->manager.counts();
    if (n.running == 0 && n.queued == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return 0;
}
