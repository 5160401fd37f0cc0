#include "vemx/server/stream_hub.hpp"

#include <algorithm>
#include <fstream>
#include <limits>
#include <stdexcept>

#include "vemx/proto/frame.hpp"

namespace vemx::server {

Outbox::Outbox(std::size_t telemetry_capacity, std::function<void()> wake)
    : capacity_(std::max<std::size_t>(1, telemetry_capacity)), wake_(std::move(wake)) {}

void Outbox::wake_if_waiting(std::unique_lock<std::mutex>& lock) {
  if (!writer_waiting_) return;
  writer_waiting_ = false;
  lock.unlock();
  wake_();
}

namespace {

class FileOnDisk final : public FileSource {
 public:
  explicit FileOnDisk(const std::filesystem::path& file) : in_(file, std::ios::binary), name_(file.string()) {
    std::error_code ec;
    size_ = std::filesystem::file_size(file, ec);
    if (!in_ || ec) throw std::runtime_error("cannot open '" + name_ + "'");
  }
  std::uint64_t size() const override { return size_; }
  std::string read(std::uint64_t offset, std::size_t n) override {
    std::string bytes(n, '\0');
    in_.seekg(std::streamoff(offset));
    in_.read(bytes.data(), std::streamsize(n));
    if (std::size_t(in_.gcount()) != n) throw std::runtime_error("cannot read '" + name_ + "' at byte " + std::to_string(offset));
    return bytes;
  }

 private:
  std::ifstream in_;
  std::string name_;
  std::uint64_t size_ = 0;
};

class BytesInMemory final : public FileSource {
 public:
  explicit BytesInMemory(std::shared_ptr<const std::string> bytes) : bytes_(std::move(bytes)) {}
  std::uint64_t size() const override { return bytes_->size(); }
  std::string read(std::uint64_t offset, std::size_t n) override { return bytes_->substr(std::size_t(offset), n); }

 private:
  std::shared_ptr<const std::string> bytes_;
};

}  // namespace

std::shared_ptr<FileSource> file_on_disk(const std::filesystem::path& file) { return std::make_shared<FileOnDisk>(file); }
std::shared_ptr<FileSource> bytes_in_memory(std::shared_ptr<const std::string> bytes) { return std::make_shared<BytesInMemory>(std::move(bytes)); }

void Outbox::push_response(std::string frame) {
  std::unique_lock lock(mutex_);
  if (closed_) return;
  Response r;
  r.frame = std::move(frame);
  outstanding_ += r.bytes();
  responses_.push_back(std::move(r));
  wake_if_waiting(lock);
}

void Outbox::push_file(std::uint64_t request_id, std::string name, std::shared_ptr<FileSource> source, std::size_t chunk_bytes,
                       std::uint32_t max_frame_bytes, std::string what) {
  std::unique_lock lock(mutex_);
  if (closed_) return;
  Response r;
  r.file = std::move(source);
  r.request_id = request_id;
  r.name = std::move(name);
  r.what = std::move(what);
  r.chunk_bytes = std::max<std::size_t>(1, chunk_bytes);
  r.max_frame_bytes = max_frame_bytes;
  outstanding_ += r.bytes();
  responses_.push_back(std::move(r));
  wake_if_waiting(lock);
}

std::uint64_t Outbox::outstanding_response_bytes() const {
  std::lock_guard lock(mutex_);
  return outstanding_;
}

bool Outbox::take_file_chunks(Response& file, std::vector<std::string>& frames, std::size_t budget) {
  const std::uint64_t size = file.file->size();
  std::size_t framed = 0;
  do {
    const std::size_t n = std::size_t(std::min<std::uint64_t>(file.chunk_bytes, size - file.offset));
    wire::Envelope e;
    e.set_request_id(file.request_id);
    try {
      auto* chunk = e.mutable_file_chunk();
      chunk->set_name(file.name);
      chunk->set_offset(file.offset);
      chunk->set_data(file.file->read(file.offset, n));
      chunk->set_last(file.offset + n == size);
    } catch (const std::exception& failure) {  // the header went out already: the answer ends with an Error
      e.mutable_error()->set_code(wire::INTERNAL);
      e.mutable_error()->set_message(file.what + ": " + file.name + " could not be read to its end: " + failure.what());
      frames.push_back(proto::encode_frame(e, file.max_frame_bytes));
      return true;
    }
    frames.push_back(proto::encode_frame(e, file.max_frame_bytes));
    file.offset += n;
    framed += n;
    std::lock_guard lock(mutex_);
    outstanding_ -= std::min<std::uint64_t>(outstanding_, n);
  } while (file.offset < size && framed < budget);
  return file.offset >= size;
}

void Outbox::push_telemetry(std::string frame, std::shared_ptr<std::atomic<std::uint64_t>> dropped, bool keep) {
  push({std::move(frame), nullptr, 0, 0, std::move(dropped), keep});
}

void Outbox::push_event(std::shared_ptr<const std::string> encoded_event, std::uint64_t request_id,
                        std::shared_ptr<std::atomic<std::uint64_t>> dropped, bool keep, std::uint32_t max_frame_bytes) {
  push({{}, std::move(encoded_event), request_id, max_frame_bytes, std::move(dropped), keep});
}

void Outbox::push(Telemetry telemetry) {
  std::unique_lock lock(mutex_);
  if (closed_) return;
  if (telemetry_.size() >= capacity_) {
    const auto oldest = std::find_if(telemetry_.begin(), telemetry_.end(), [](const Telemetry& t) { return !t.keep; });
    if (oldest != telemetry_.end()) {
      if (oldest->dropped) oldest->dropped->fetch_add(1, std::memory_order_relaxed);
      telemetry_.erase(oldest);
    }
  }
  telemetry_.push_back(std::move(telemetry));
  wake_if_waiting(lock);
}

bool Outbox::take(std::vector<std::string>& frames) {
  std::unique_lock lock(mutex_);
  if (closed_ || (responses_.empty() && telemetry_.empty())) {
    writer_waiting_ = !closed_;
    return false;
  }
  // Responses in order up to the first file not yet done; that file gives at most kFileBytesPerTake.
  while (!responses_.empty() && !closed_) {
    if (!responses_.front().file) {
      outstanding_ -= std::min<std::uint64_t>(outstanding_, responses_.front().frame.size());
      frames.push_back(std::move(responses_.front().frame));
      responses_.pop_front();
      continue;
    }
    // Only this writer takes, so the front stays put while the file is read without the lock (pushes go
    // to the back; a close() clears the lane, seen when the lock is back).
    Response file = std::move(responses_.front());
    lock.unlock();
    const bool done = take_file_chunks(file, frames, kFileBytesPerTake);
    lock.lock();
    if (closed_) return true;
    if (done) {
      outstanding_ -= std::min<std::uint64_t>(outstanding_, file.bytes());  // what a failed read left
      responses_.pop_front();
      continue;
    }
    responses_.front() = std::move(file);
    break;
  }
  for (auto& t : telemetry_) {
    if (!t.event) {
      frames.push_back(std::move(t.frame));
      continue;
    }
    // Framed now: its drop count is the subscription's as the event leaves (every drop before it included).
    frames.push_back(proto::encode_event_frame(t.request_id, *t.event, t.dropped->load(std::memory_order_relaxed), t.max_frame_bytes));
  }
  telemetry_.clear();
  return true;
}

void Outbox::close() {
  std::unique_lock lock(mutex_);
  closed_ = true;
  responses_.clear();
  outstanding_ = 0;
  telemetry_.clear();
  wake_if_waiting(lock);
}

bool Outbox::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

void StreamHub::subscribe(std::uint64_t subscription_id, std::shared_ptr<Outbox> outbox, std::uint64_t request_id, std::string trial_id,
                          StreamMask streams, double map_period_s, std::string memory) {
  std::unique_lock lock(mutex_);
  Subscription s;
  s.id = subscription_id;
  s.request_id = request_id;
  s.trial_id = std::move(trial_id);
  s.memory = std::move(memory);
  s.streams = streams;
  s.map_period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(map_period_s));
  s.owner = outbox.get();
  s.outbox = outbox;
  s.dropped = std::make_shared<std::atomic<std::uint64_t>>(0);
  s.map_mutex = std::make_shared<std::mutex>();
  s.last_map = std::make_shared<std::map<std::string, Clock::time_point>>();
  subscriptions_.push_back(std::move(s));
}

bool StreamHub::unsubscribe(std::uint64_t id, const Outbox* owner) {
  std::unique_lock lock(mutex_);
  const auto it = std::find_if(subscriptions_.begin(), subscriptions_.end(), [&](const Subscription& s) { return s.id == id && s.owner == owner; });
  if (it == subscriptions_.end()) return false;
  subscriptions_.erase(it);
  return true;
}

void StreamHub::drop(const Outbox* owner) {
  std::unique_lock lock(mutex_);
  std::erase_if(subscriptions_, [&](const Subscription& s) { return s.owner == owner; });
}

bool StreamHub::map_due(const Subscription& s, const std::string& trial_id, Clock::time_point now, bool claim) const {
  std::lock_guard lock(*s.map_mutex);
  const auto it = s.last_map->find(trial_id);
  if (it != s.last_map->end() && now - it->second < s.map_period) return false;
  if (claim) (*s.last_map)[trial_id] = now;
  return true;
}

template <class Wanted>
void StreamHub::deliver(const std::string& trial_id, wire::TrialEvent& event, Wanted&& wanted) {
  event.set_trial_id(trial_id);
  event.set_published_unix_us(
      std::uint64_t(std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count()));
  event.clear_dropped();
  const auto encoded = std::make_shared<const std::string>(event.SerializeAsString());  // once for every subscriber
  const bool keep = event.has_end();
  std::shared_lock lock(mutex_);
  for (const Subscription& s : subscriptions_) {
    if (!wanted(s)) continue;
    auto outbox = s.outbox.lock();
    if (!outbox) continue;
    // Too large for a frame with any drop count (a huge map): counted as dropped.
    if (proto::event_frame_bytes(s.request_id, encoded->size(), std::numeric_limits<std::uint64_t>::max()) > max_frame_bytes_) {
      s.dropped->fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    outbox->push_event(encoded, s.request_id, s.dropped, keep, max_frame_bytes_);
  }
}

void StreamHub::publish(const std::string& trial_id, wire::Stream stream, wire::TrialEvent event) {
  const auto now = Clock::now();
  deliver(trial_id, event, [&](const Subscription& s) {
    if (!(s.streams & stream_bit(stream)) || (!s.trial_id.empty() && s.trial_id != trial_id)) return false;
    return stream != wire::MAP || map_due(s, trial_id, now, true);
  });
}

void StreamHub::publish_memory(const std::string& memory, const std::string& trial_id, wire::TrialEvent event) {
  deliver(trial_id, event, [&](const Subscription& s) { return (s.streams & stream_bit(wire::MEMORY)) && (s.memory.empty() || s.memory == memory); });
}

bool StreamHub::wants(const std::string& trial_id, wire::Stream stream) const {
  const auto now = Clock::now();
  std::shared_lock lock(mutex_);
  for (const Subscription& s : subscriptions_) {
    if (!(s.streams & stream_bit(stream)) || (!s.trial_id.empty() && s.trial_id != trial_id)) continue;
    if (stream != wire::MAP || map_due(s, trial_id, now, false)) return true;
  }
  return false;
}

std::size_t StreamHub::subscriptions() const {
  std::shared_lock lock(mutex_);
  return subscriptions_.size();
}

std::uint64_t StreamHub::dropped_total() const {
  std::shared_lock lock(mutex_);
  std::uint64_t total = 0;
  for (const Subscription& s : subscriptions_) total += s.dropped->load(std::memory_order_relaxed);
  return total;
}

}  // namespace vemx::server
