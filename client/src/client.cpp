#include "vemx/client/client.hpp"

#include <utility>  // Boost 1.74's awaitable.hpp uses std::exchange without it

#include <openssl/evp.h>
#include <boost/asio.hpp>
#include <boost/asio/ssl.hpp>
#include <nlohmann/json.hpp>

#include <charconv>
#include <deque>
#include <mutex>
#include <thread>

#include "vemx/proto/frame.hpp"

namespace vemx::client {

namespace asio = boost::asio;
using asio::ip::tcp;

RemoteError::RemoteError(wire::ErrorCode code, const std::string& message)
    : std::runtime_error(wire::ErrorCode_Name(code) + ": " + message), code_(code) {}

Endpoint parse_endpoint(const std::string& text) {
  const auto colon = text.rfind(':');
  Endpoint e;
  int port = -1;
  if (colon != std::string::npos && colon > 0 && colon + 1 < text.size()) {
    const auto r = std::from_chars(text.data() + colon + 1, text.data() + text.size(), port);
    if (r.ec != std::errc() || r.ptr != text.data() + text.size()) port = -1;
  }
  if (port < 1 || port > 65535) throw std::invalid_argument("'" + text + "' is not HOST:PORT");
  e.host = text.substr(0, colon);
  if (e.host.size() > 2 && e.host.front() == '[' && e.host.back() == ']') e.host = e.host.substr(1, e.host.size() - 2);
  e.port = std::uint16_t(port);
  return e;
}

struct Client::Impl {
  asio::io_context io;
  asio::strand<asio::io_context::executor_type> strand{io.get_executor()};
  tcp::socket socket{strand};
  std::unique_ptr<asio::ssl::context> tls_context;
  std::unique_ptr<asio::ssl::stream<tcp::socket&>> tls;  // over socket; null: plain TCP
  std::thread thread;
  proto::FrameDecoder decoder;
  wire::Welcome welcome;

  struct Pending {
    std::promise<wire::Envelope> answer;                    // a single answer
    std::function<bool(const wire::Envelope&)> on_message;  // or a stream of them
    std::promise<void> done;
    std::mutex callback_mutex;  // held while on_message runs
    bool abandoned = false;     // the waiter gave up (timed out): on_message must not run any more
  };
  std::recursive_mutex handler_mutex;  // guards on_event and on_disconnect; held while they run (recursive: they may replace themselves)
  std::function<void(const wire::TrialEvent&)> on_event;
  std::function<void(const std::string&)> on_disconnect;
  bool disconnect_told = false;  // handler_mutex: on_disconnect has been called (once per handler)
  std::mutex mutex;              // guards everything below
  std::map<std::uint64_t, std::shared_ptr<Pending>> pending;
  std::uint64_t next_id = 1;
  std::deque<std::string> outgoing;  // strand only
  bool writing = false;              // strand only
  bool connected = false;
  std::string failure;  // why the connection ended
  std::string goodbye;  // the server's last error before it hangs up

  ~Impl() {
    {
      std::lock_guard lock(handler_mutex);  // not told of the close that follows
      on_disconnect = nullptr;
    }
    asio::post(strand, [this] {
      boost::system::error_code ec;
      socket.shutdown(tcp::socket::shutdown_both, ec);
      socket.close(ec);
    });
    if (thread.joinable()) thread.join();
  }

  std::uint64_t enqueue(wire::Envelope envelope, std::shared_ptr<Pending> waiter) {
    std::uint64_t id;
    {
      std::lock_guard lock(mutex);
      if (!connected) throw ConnectionError("not connected: " + failure);
      id = next_id++;
      if (waiter) pending[id] = std::move(waiter);
    }
    envelope.set_request_id(id);
    std::string frame = proto::encode_frame(envelope, welcome.max_frame_bytes() ? welcome.max_frame_bytes() : proto::kDefaultMaxFrameBytes);
    asio::post(strand, [this, frame = std::move(frame)]() mutable {
      outgoing.push_back(std::move(frame));
      if (!writing) write_next();
    });
    return id;
  }

  void write_next() {
    if (outgoing.empty()) {
      writing = false;
      return;
    }
    writing = true;
    auto written = asio::bind_executor(strand, [this](boost::system::error_code ec, std::size_t) {
      outgoing.pop_front();
      if (ec) return fail("write: " + ec.message());
      write_next();
    });
    if (tls)
      asio::async_write(*tls, asio::buffer(outgoing.front()), std::move(written));
    else
      asio::async_write(socket, asio::buffer(outgoing.front()), std::move(written));
  }

  void read_next() {
    auto buffer = std::make_shared<std::vector<char>>(64 * 1024);
    auto handler = asio::bind_executor(strand, [this, buffer](boost::system::error_code ec, std::size_t n) {
      if (ec) {
        std::string why;
        {
          std::lock_guard lock(mutex);
          why = goodbye;
        }
        return fail(!why.empty() ? why : ec == asio::error::eof ? "the server closed the connection" : ec.message());
      }
      decoder.feed(buffer->data(), n);
      try {
        while (auto payload = decoder.next()) deliver(proto::decode_envelope(*payload));
      } catch (const proto::FrameError& e) {
        return fail(e.what());
      }
      read_next();
    });
    if (tls)
      tls->async_read_some(asio::buffer(*buffer), std::move(handler));
    else
      socket.async_read_some(asio::buffer(*buffer), std::move(handler));
  }

  void deliver(wire::Envelope envelope) {
    if (envelope.body_case() == wire::Envelope::kEvent) {
      std::lock_guard lock(handler_mutex);  // on_event() waits for a call in progress
      if (on_event) on_event(envelope.event());
      return;
    }
    if (envelope.request_id() == 0 && envelope.body_case() == wire::Envelope::kError) {
      // Not an answer to one request: the server is about to hang up (it closes the connection once what it
      // owes is written, so keep reading until then).
      std::lock_guard lock(mutex);
      goodbye = wire::ErrorCode_Name(envelope.error().code()) + ": " + envelope.error().message();
      return;
    }
    std::shared_ptr<Pending> waiter;
    {
      std::lock_guard lock(mutex);
      const auto it = pending.find(envelope.request_id());
      if (it == pending.end()) return;  // an answer nobody waits for (e.g. to a send())
      waiter = it->second;
      const bool last = envelope.body_case() == wire::Envelope::kError || !waiter->on_message;
      if (last) pending.erase(it);
    }
    if (envelope.body_case() == wire::Envelope::kError) {
      const auto error = std::make_exception_ptr(RemoteError(envelope.error().code(), envelope.error().message()));
      if (waiter->on_message)
        waiter->done.set_exception(error);
      else
        waiter->answer.set_exception(error);
      return;
    }
    if (!waiter->on_message) return waiter->answer.set_value(std::move(envelope));
    bool finished = false;
    std::lock_guard callback(waiter->callback_mutex);
    if (waiter->abandoned) return;
    try {
      finished = waiter->on_message(envelope);
    } catch (...) {
      finished = true;
      waiter->done.set_exception(std::current_exception());
      std::lock_guard lock(mutex);
      pending.erase(envelope.request_id());
      return;
    }
    if (finished) {
      {
        std::lock_guard lock(mutex);
        pending.erase(envelope.request_id());
      }
      waiter->done.set_value();
    }
  }

  /// A request answered by several messages, waited for; on a timeout `on_message` is never called again.
  void stream(wire::Envelope request, std::function<bool(const wire::Envelope&)> on_message, Client::Timeout timeout, const char* what) {
    auto waiter = std::make_shared<Pending>();
    waiter->on_message = std::move(on_message);
    auto done = waiter->done.get_future();
    enqueue(std::move(request), waiter);
    if (done.wait_for(timeout) != std::future_status::ready) {
      std::lock_guard callback(waiter->callback_mutex);
      waiter->abandoned = true;
      throw ConnectionError(std::string(what) + ": no answer in time");
    }
    done.get();
  }

  void fail(const std::string& why) {
    std::map<std::uint64_t, std::shared_ptr<Pending>> orphans;
    {
      std::lock_guard lock(mutex);
      if (!connected && !failure.empty()) return;
      connected = false;
      failure = why;
      orphans.swap(pending);
    }
    for (auto& [id, waiter] : orphans) {
      const auto error = std::make_exception_ptr(ConnectionError("connection lost: " + why));
      if (waiter->on_message)
        waiter->done.set_exception(error);
      else
        waiter->answer.set_exception(error);
    }
    boost::system::error_code ec;
    socket.close(ec);
    std::lock_guard lock(handler_mutex);
    if (on_disconnect && !disconnect_told) {
      disconnect_told = true;
      on_disconnect(why);
    }
  }
};

Client::Client(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Client::~Client() = default;

namespace {

/// The TLS client context: TLS 1.2 or newer, the peer verified against `ca_file` (or the system's CAs).
std::unique_ptr<asio::ssl::context> tls_context(const Tls& tls) {
  auto context = std::make_unique<asio::ssl::context>(asio::ssl::context::tls_client);
  context->set_options(asio::ssl::context::default_workarounds);
  SSL_CTX_set_min_proto_version(context->native_handle(), TLS1_2_VERSION);
  boost::system::error_code ec;
  if (tls.ca_file.empty())
    context->set_default_verify_paths(ec);
  else
    context->load_verify_file(tls.ca_file, ec);
  if (ec)
    throw ConnectionError("TLS: cannot load the CA certificates" + (tls.ca_file.empty() ? "" : " of '" + tls.ca_file + "'") + ": " + ec.message());
  context->set_verify_mode(asio::ssl::verify_peer);
  return context;
}

}  // namespace

std::unique_ptr<Client> Client::connect(const Endpoint& endpoint, const std::string& token, Timeout timeout, const Tls& tls) {
  auto impl = std::make_unique<Impl>();
  boost::system::error_code ec;
  tcp::resolver resolver(impl->io);
  const auto endpoints = resolver.resolve(endpoint.host, std::to_string(endpoint.port), ec);
  if (ec) throw ConnectionError("cannot resolve " + endpoint.host + ": " + ec.message());
  // Connect with a deadline: run the io_context on this thread until the connect completes or times out.
  bool done = false;
  asio::async_connect(impl->socket, endpoints, [&](boost::system::error_code e, const tcp::endpoint&) {
    ec = e;
    done = true;
  });
  impl->io.run_for(timeout);
  if (!done) throw ConnectionError("cannot connect to " + endpoint.host + ":" + std::to_string(endpoint.port) + ": timed out");
  if (ec) throw ConnectionError("cannot connect to " + endpoint.host + ":" + std::to_string(endpoint.port) + ": " + ec.message());
  impl->io.restart();
  impl->socket.set_option(tcp::no_delay(true), ec);
  if (tls.enabled) {
    const std::string where = endpoint.host + ":" + std::to_string(endpoint.port);
    impl->tls_context = tls_context(tls);
    impl->tls = std::make_unique<asio::ssl::stream<tcp::socket&>>(impl->socket, *impl->tls_context);
    impl->tls->set_verify_callback(asio::ssl::host_name_verification(endpoint.host));
    SSL_set_tlsext_host_name(impl->tls->native_handle(), endpoint.host.c_str());  // SNI, for a proxy in front
    done = false;
    impl->tls->async_handshake(asio::ssl::stream_base::client, [&](boost::system::error_code e) {
      ec = e;
      done = true;
    });
    impl->io.run_for(timeout);
    if (!done) throw ConnectionError("TLS handshake with " + where + ": timed out");
    if (ec) {
      std::string why = ec.message();
      const bool ssl = ec.category() == asio::error::get_ssl_category();
      if (ssl && ERR_GET_REASON(ec.value()) == SSL_R_WRONG_VERSION_NUMBER) why += " (the server's port speaks plain TCP, not TLS)";
      if (ssl && ERR_GET_REASON(ec.value()) == SSL_R_CERTIFICATE_VERIFY_FAILED)
        why += " (the server's certificate is not signed by a trusted CA, or not issued for " + endpoint.host + ")";
      throw ConnectionError("TLS handshake with " + where + " failed: " + why);
    }
    impl->io.restart();
  }
  impl->connected = true;
  Impl* raw = impl.get();
  asio::post(raw->strand, [raw] { raw->read_next(); });
  raw->thread = std::thread([raw] { raw->io.run(); });
  std::unique_ptr<Client> client(new Client(std::move(impl)));

  wire::Envelope hello;
  hello.mutable_hello()->add_versions(proto::kProtocolVersion);
  hello.mutable_hello()->set_token(token);
  hello.mutable_hello()->set_client("vemx-client 0.1.0");
  client->impl_->welcome = client->call(std::move(hello), timeout).welcome();
  return client;
}

const wire::Welcome& Client::welcome() const { return impl_->welcome; }

void Client::on_disconnect(std::function<void(const std::string& why)> handler) {
  std::lock_guard lock(impl_->handler_mutex);
  impl_->on_disconnect = std::move(handler);
  impl_->disconnect_told = false;
  std::string why;
  {
    std::lock_guard state(impl_->mutex);
    if (impl_->connected) return;
    why = impl_->failure;
  }
  if (impl_->on_disconnect) {
    impl_->disconnect_told = true;
    impl_->on_disconnect(why);
  }
}

bool Client::connected() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->connected;
}

std::string Client::failure() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->failure;
}

std::future<wire::Envelope> Client::request(wire::Envelope request) {
  auto waiter = std::make_shared<Impl::Pending>();
  auto future = waiter->answer.get_future();
  impl_->enqueue(std::move(request), waiter);
  return future;
}

std::future<void> Client::request_stream(wire::Envelope request, std::function<bool(const wire::Envelope&)> on_message) {
  auto waiter = std::make_shared<Impl::Pending>();
  waiter->on_message = std::move(on_message);
  auto future = waiter->done.get_future();
  impl_->enqueue(std::move(request), waiter);
  return future;
}

std::uint64_t Client::send(wire::Envelope envelope) { return impl_->enqueue(std::move(envelope), nullptr); }

void Client::on_event(std::function<void(const wire::TrialEvent&)> handler) {
  std::lock_guard lock(impl_->handler_mutex);
  impl_->on_event = std::move(handler);
}

namespace {
template <typename Future>
void wait_for(Future& future, Client::Timeout timeout, const char* what) {
  if (future.wait_for(timeout) != std::future_status::ready) throw ConnectionError(std::string(what) + ": no answer in time");
}
}  // namespace

wire::Envelope Client::call(wire::Envelope request, Timeout timeout) {
  const std::string name = proto::body_name(request);
  auto future = this->request(std::move(request));
  wait_for(future, timeout, name.c_str());
  return future.get();
}

wire::Status Client::status() {
  wire::Envelope e;
  e.mutable_status_request();
  return call(std::move(e)).status();
}

wire::TrialStarted Client::start_trial(const wire::StartTrial& start) {
  wire::Envelope e;
  *e.mutable_start_trial() = start;
  return call(std::move(e)).trial_started();
}

wire::TrialStopping Client::stop_trial(const std::string& trial_id) {
  wire::Envelope e;
  e.mutable_stop_trial()->set_trial_id(trial_id);
  return call(std::move(e)).trial_stopping();
}

std::vector<wire::TrialInfo> Client::list_trials(std::uint32_t limit) {
  wire::Envelope e;
  e.mutable_list_trials()->set_limit(limit);
  const auto answer = call(std::move(e));
  return {answer.trial_list().trials().begin(), answer.trial_list().trials().end()};
}

std::uint64_t Client::subscribe(const std::string& trial_id, const std::vector<wire::Stream>& streams, double map_period_s) {
  wire::Envelope e;
  e.mutable_subscribe()->set_trial_id(trial_id);
  for (auto s : streams) e.mutable_subscribe()->add_streams(s);
  e.mutable_subscribe()->set_map_period_s(map_period_s);
  return call(std::move(e)).subscribed().subscription_id();
}

void Client::unsubscribe(std::uint64_t subscription_id) {
  wire::Envelope e;
  e.mutable_unsubscribe()->set_subscription_id(subscription_id);
  call(std::move(e));
}

namespace {
/// The SHA-256 of `bytes` in lower-case hex, as the server announces a file's.
std::string sha256_hex(const std::string& bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr) != 1) throw ConnectionError("sha256: OpenSSL failed");
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) hex += {kHex[digest[i] >> 4], kHex[digest[i] & 15]};
  return hex;
}

/// Collects FileChunks into files; returns true once every expected file is complete.
struct FileCollector {
  std::map<std::string, std::uint64_t> expected;  // name -> size
  std::map<std::string, std::string> files;
  std::size_t complete = 0;
  bool add(const wire::FileChunk& c) {
    const auto it = expected.find(c.name());
    if (it == expected.end()) throw ConnectionError("file chunk of an unexpected file '" + c.name() + "'");
    std::string& data = files[c.name()];
    if (c.offset() != data.size())
      throw ConnectionError(c.name() + ": a chunk at " + std::to_string(c.offset()) + ", expected " + std::to_string(data.size()));
    data += c.data();
    if (c.last()) {
      if (data.size() != it->second)
        throw ConnectionError(c.name() + ": " + std::to_string(data.size()) + " bytes, announced " + std::to_string(it->second));
      ++complete;
    }
    return complete == expected.size();
  }
};
}  // namespace

ReportFiles Client::get_report(const std::string& trial_id, bool include_files, Timeout timeout, bool include_recording) {
  wire::Envelope e;
  e.mutable_get_report()->set_trial_id(trial_id);
  e.mutable_get_report()->set_include_files(include_files);
  e.mutable_get_report()->set_include_recording(include_recording);
  ReportFiles out;
  FileCollector files;
  impl_->stream(
      std::move(e),
      [&](const wire::Envelope& m) {
    if (m.has_report_header()) {
      out.header = m.report_header();
      for (const auto& f : out.header.files()) files.expected[f.name()] = f.size();
      return files.expected.empty();
    }
    if (m.has_file_chunk()) return files.add(m.file_chunk());
    throw ConnectionError("get_report: an unexpected answer");
      },
      timeout, "get_report");
  out.files = std::move(files.files);
  for (const auto& f : out.header.files())
    if (const std::string got = sha256_hex(out.files[f.name()]); got != f.sha256())
      throw ConnectionError("get_report: " + f.name() + " hashes to " + got + ", the server announced " + f.sha256());
  return out;
}

std::vector<wire::ModelInfo> Client::list_models() {
  wire::Envelope e;
  e.mutable_list_models();
  const auto answer = call(std::move(e));
  return {answer.model_list().models().begin(), answer.model_list().models().end()};
}

wire::ModelInfo Client::upload_model(const std::string& weights, const std::string& manifest_json, const std::string& tag, Timeout timeout) {
  const auto manifest = nlohmann::json::parse(manifest_json, nullptr, false);
  if (manifest.is_discarded() || !manifest.is_object() || !manifest.contains("id") || !manifest["id"].is_string())
    throw std::invalid_argument("manifest: not a JSON object with the weights' sha256 as its id");
  wire::Envelope begin;
  auto* u = begin.mutable_upload_model();
  u->set_size(weights.size());
  u->set_sha256(manifest["id"].get<std::string>());
  u->set_manifest_json(manifest_json);
  u->set_tag(tag);
  const wire::UploadReady ready = call(std::move(begin), timeout).upload_ready();
  const std::size_t chunk = std::max<std::size_t>(1024, ready.chunk_bytes());
  std::future<wire::Envelope> stored;
  std::size_t offset = 0;
  do {
    const std::size_t n = std::min(chunk, weights.size() - offset);
    wire::Envelope e;
    auto* c = e.mutable_upload_chunk();
    c->set_upload_id(ready.upload_id());
    c->set_offset(offset);
    c->set_data(weights.data() + offset, n);
    offset += n;
    c->set_last(offset == weights.size());
    if (c->last())
      stored = request(std::move(e));
    else
      send(std::move(e));
  } while (offset < weights.size());
  wait_for(stored, timeout, "upload_model");
  return stored.get().model_stored().model();
}

std::pair<wire::ModelInfo, std::string> Client::download_model(const std::string& model, Timeout timeout) {
  wire::Envelope e;
  e.mutable_download_model()->set_model(model);
  wire::ModelInfo info;
  FileCollector files;
  impl_->stream(
      std::move(e),
      [&](const wire::Envelope& m) {
    if (m.has_model_header()) {
      info = m.model_header().model();
      files.expected[info.id() + ".pt"] = m.model_header().size();
      return false;
    }
    if (m.has_file_chunk()) return files.add(m.file_chunk());
    throw ConnectionError("download_model: an unexpected answer");
      },
      timeout, "download_model");
  return {info, std::move(files.files[info.id() + ".pt"])};
}

wire::ModelInfo Client::tag_model(const std::string& model, const std::string& tag) {
  wire::Envelope e;
  e.mutable_tag_model()->set_model(model);
  e.mutable_tag_model()->set_tag(tag);
  return call(std::move(e)).model_tagged().model();
}

wire::ModelSwapped Client::swap_model(const std::string& model, const std::string& role, const std::string& trial_id) {
  wire::Envelope e;
  e.mutable_swap_model()->set_model(model);
  e.mutable_swap_model()->set_role(role);
  e.mutable_swap_model()->set_trial_id(trial_id);
  return call(std::move(e)).model_swapped();
}

nlohmann::json to_json(const wire::MemoryVersion& v) {
  return {{"memory", v.memory()},
          {"version", v.version()},
          {"model_id", v.model_id()},
          {"parent_model_id", v.parent_model_id()},
          {"reason", v.reason()},
          {"trial_id", v.trial_id()},
          {"steps", v.steps()},
          {"clips_learned", v.clips_learned()},
          {"held_out_ssim", v.has_held_out_ssim() ? nlohmann::json(v.held_out_ssim()) : nlohmann::json(nullptr)},
          {"created_utc", v.created_utc()}};
}

std::uint64_t Client::subscribe_memory(const std::string& memory) {
  wire::Envelope e;
  e.mutable_subscribe()->add_streams(wire::MEMORY);
  e.mutable_subscribe()->set_memory(memory);
  return call(std::move(e)).subscribed().subscription_id();
}

wire::MemoryInfo Client::create_memory(const std::string& name, const std::string& from) {
  wire::Envelope e;
  e.mutable_create_memory()->set_name(name);
  e.mutable_create_memory()->set_from(from);
  return call(std::move(e)).memory_created().memory();
}

std::vector<wire::MemoryInfo> Client::list_memories() {
  wire::Envelope e;
  e.mutable_list_memories();
  const auto answer = call(std::move(e));
  return {answer.memory_list().memories().begin(), answer.memory_list().memories().end()};
}

wire::MemoryHistory Client::memory_history(const std::string& name) {
  wire::Envelope e;
  e.mutable_get_memory_history()->set_name(name);
  return call(std::move(e)).memory_history();
}

wire::MemoryVersion Client::snapshot_memory(const std::string& name, const std::string& tag) {
  wire::Envelope e;
  e.mutable_snapshot_memory()->set_name(name);
  e.mutable_snapshot_memory()->set_tag(tag);
  return call(std::move(e)).memory_snapshotted().version();
}

wire::MemoryVersion Client::reset_memory(const std::string& name, const std::string& to) {
  wire::Envelope e;
  e.mutable_reset_memory()->set_name(name);
  e.mutable_reset_memory()->set_to(to);
  return call(std::move(e)).memory_reset().version();
}

void Client::delete_memory(const std::string& name) {
  wire::Envelope e;
  e.mutable_delete_memory()->set_name(name);
  call(std::move(e));
}

}  // namespace vemx::client
