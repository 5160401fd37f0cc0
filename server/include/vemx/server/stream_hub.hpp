#pragma once
// Telemetry fan-out. Trials publish events from their own threads; each connection has an Outbox whose
// telemetry lane is bounded: when a subscriber does not keep up, its oldest telemetry is dropped and
// counted, so nothing a subscriber does can slow or block a trial. Responses have their own lane and are
// never dropped.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <vector>

#include "vemx.pb.h"

namespace vemx::server {

/// The bytes of a file answer (PROTOCOL.md §7), read as the connection's writer takes its chunks, so that
/// a file is never queued whole as frames.
class FileSource {
 public:
  virtual ~FileSource() = default;
  virtual std::uint64_t size() const = 0;
  /// `n` bytes from `offset`; throws std::runtime_error when they cannot be read.
  virtual std::string read(std::uint64_t offset, std::size_t n) = 0;
};
/// A file on disk, opened now (throws std::runtime_error when it cannot be); read piece by piece.
std::shared_ptr<FileSource> file_on_disk(const std::filesystem::path& file);
/// Bytes already in memory (a report out of the trial store), shared, not copied.
std::shared_ptr<FileSource> bytes_in_memory(std::shared_ptr<const std::string> bytes);

/// One connection's outgoing frames (each already length-prefixed).
class Outbox {
 public:
  /// At most this many bytes of file chunks are framed per take(): a file goes out as the socket drains.
  static constexpr std::size_t kFileBytesPerTake = 4u << 20;
  /// `wake` is called, from any thread, when a frame arrives while the connection's writer waits.
  Outbox(std::size_t telemetry_capacity, std::function<void()> wake);

  void push_response(std::string frame);
  /// A file's FileChunks (request id, name, at most `chunk_bytes` each, `last` on the final one), in the
  /// response lane's order, framed only when taken. A read that fails midway ends the answer with an
  /// INTERNAL Error naming `what` (e.g. "download_model").
  void push_file(std::uint64_t request_id, std::string name, std::shared_ptr<FileSource> source, std::size_t chunk_bytes,
                 std::uint32_t max_frame_bytes, std::string what);
  /// Response bytes not yet taken: queued frames and what is left of queued files (the reader stops
  /// reading requests while this is above the connection's bound).
  std::uint64_t outstanding_response_bytes() const;
  /// Drops the oldest telemetry frame when the lane is full and counts it against its subscription.
  /// A `keep` frame (a trial's end) is never the one dropped: the lane may hold more than its capacity
  /// when every frame in it is to be kept.
  void push_telemetry(std::string frame, std::shared_ptr<std::atomic<std::uint64_t>> dropped, bool keep = false);
  /// A subscription's event (encoded once for every subscriber), framed when it is taken, so that its
  /// `dropped` is the subscription's count at the moment it leaves: the first event after a gap carries the
  /// gap (PROTOCOL.md §6.2). Dropped and kept as push_telemetry's frames are. Its frame, with the largest
  /// drop count, must fit `max_frame_bytes` (the hub checks before).
  void push_event(std::shared_ptr<const std::string> encoded_event, std::uint64_t request_id, std::shared_ptr<std::atomic<std::uint64_t>> dropped,
                  bool keep, std::uint32_t max_frame_bytes);
  /// Everything queued, responses first. Returns false and nothing when empty, after which the next push
  /// calls `wake`.
  bool take(std::vector<std::string>& frames);
  /// No more frames are taken after this.
  void close();
  bool closed() const;

 private:
  struct Telemetry {
    std::string frame;                         ///< a whole frame, or empty for an event framed when taken:
    std::shared_ptr<const std::string> event;  ///< its encoded TrialEvent (without `dropped`)
    std::uint64_t request_id = 0;
    std::uint32_t max_frame_bytes = 0;
    std::shared_ptr<std::atomic<std::uint64_t>> dropped;
    bool keep = false;
  };
  struct Response {
    std::string frame;  ///< a whole frame, or empty for a file:
    std::shared_ptr<FileSource> file;
    std::uint64_t request_id = 0, offset = 0;
    std::string name, what;
    std::size_t chunk_bytes = 0;
    std::uint32_t max_frame_bytes = 0;
    std::uint64_t bytes() const { return file ? file->size() - offset : frame.size(); }
  };
  void push(Telemetry telemetry);
  void wake_if_waiting(std::unique_lock<std::mutex>& lock);
  /// Frames chunks of the file at the front of the response lane, read without the lock (only the writer
  /// takes); returns whether the file is done.
  bool take_file_chunks(Response& file, std::vector<std::string>& frames, std::size_t budget);

  const std::size_t capacity_;
  const std::function<void()> wake_;
  mutable std::mutex mutex_;
  std::deque<Response> responses_;
  std::uint64_t outstanding_ = 0;  ///< Response::bytes() summed over responses_
  std::deque<Telemetry> telemetry_;
  bool writer_waiting_ = false;
  bool closed_ = false;
};

/// Which streams a subscription asked for, as a bit per wire::Stream.
using StreamMask = std::uint32_t;
constexpr StreamMask stream_bit(wire::Stream s) { return StreamMask(1) << int(s); }

class StreamHub {
 public:
  using Clock = std::chrono::steady_clock;
  /// Events larger than `max_frame_bytes` once encoded (a huge map) are counted as dropped.
  explicit StreamHub(std::uint32_t max_frame_bytes = 16u << 20) : max_frame_bytes_(max_frame_bytes) {}

  /// A fresh subscription id, so that a connection can answer Subscribe before the first event can arrive.
  std::uint64_t reserve_id() { return next_id_.fetch_add(1); }
  /// trial_id empty: every trial; memory empty: every memory's versions (with the MEMORY stream).
  void subscribe(std::uint64_t subscription_id, std::shared_ptr<Outbox> outbox, std::uint64_t request_id, std::string trial_id, StreamMask streams,
                 double map_period_s, std::string memory = {});
  /// Only the connection that made a subscription may end it; returns false otherwise.
  bool unsubscribe(std::uint64_t subscription_id, const Outbox* owner);
  /// Ends every subscription of a closed connection.
  void drop(const Outbox* owner);

  /// Sends `event` (its body set) to every subscription that wants this trial and stream; sets the
  /// trial id, and per subscriber the request id and the drop count. MAP goes only to subscriptions whose
  /// map period has passed.
  void publish(const std::string& trial_id, wire::Stream stream, wire::TrialEvent event);
  /// Whether any subscription wants this trial's stream now (MAP: whose period has passed), so that a
  /// trial builds an event only when someone will receive it.
  bool wants(const std::string& trial_id, wire::Stream stream) const;
  /// A memory's new version (its body set) to every MEMORY subscription that follows this memory, whatever
  /// trial it names; `trial_id` is the learning trial that committed it, or empty.
  void publish_memory(const std::string& memory, const std::string& trial_id, wire::TrialEvent event);

  std::size_t subscriptions() const;
  std::uint64_t dropped_total() const;

 private:
  struct Subscription {
    std::uint64_t id = 0;
    std::uint64_t request_id = 0;
    std::string trial_id;
    std::string memory;
    StreamMask streams = 0;
    Clock::duration map_period{};
    std::weak_ptr<Outbox> outbox;
    const Outbox* owner = nullptr;
    std::shared_ptr<std::atomic<std::uint64_t>> dropped;
    std::shared_ptr<std::mutex> map_mutex;  ///< guards last_map
    std::shared_ptr<std::map<std::string, Clock::time_point>> last_map;
  };
  bool map_due(const Subscription& s, const std::string& trial_id, Clock::time_point now, bool claim) const;
  /// Stamps and encodes `event` once, then queues it for each subscription `wanted` accepts.
  template <class Wanted>
  void deliver(const std::string& trial_id, wire::TrialEvent& event, Wanted&& wanted);

  const std::uint32_t max_frame_bytes_;
  mutable std::shared_mutex mutex_;
  std::vector<Subscription> subscriptions_;
  std::atomic<std::uint64_t> next_id_{1};
};

}  // namespace vemx::server
