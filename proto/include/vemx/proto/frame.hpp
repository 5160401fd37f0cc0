#pragma once
// Framing of the vemx protocol: a 4-byte big-endian length, then an encoded Envelope. Bytes in, frames
// out; no sockets here (the server and the client bring their own).

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "vemx.pb.h"

namespace vemx::proto {

constexpr std::uint32_t kDefaultMaxFrameBytes = 16u << 20;  ///< 16 MiB
constexpr std::uint32_t kDefaultChunkBytes = 1u << 20;      ///< file chunks well inside a frame
constexpr std::size_t kLengthPrefixBytes = 4;
constexpr wire::ProtocolVersion kProtocolVersion = wire::PROTOCOL_VERSION_1;

/// A frame that cannot be taken, with the protocol's error code for it.
class FrameError : public std::runtime_error {
 public:
  FrameError(wire::ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  wire::ErrorCode code() const { return code_; }

 private:
  wire::ErrorCode code_;
};

/// The length prefix and the encoded envelope. Throws FrameError(FRAME_TOO_LARGE) above max_frame_bytes.
std::string encode_frame(const wire::Envelope& envelope, std::uint32_t max_frame_bytes = kDefaultMaxFrameBytes);

/// The frame of Envelope{request_id, event} built around an already encoded TrialEvent (without its
/// `dropped` field, which is appended here when non-zero): a fan-out encodes an event once and frames it
/// per subscriber. Decodes to the same message as encode_frame would write (fields in another order).
std::string encode_event_frame(std::uint64_t request_id, std::string_view encoded_event, std::uint64_t dropped,
                               std::uint32_t max_frame_bytes = kDefaultMaxFrameBytes);
/// The payload size encode_event_frame gives (without the length prefix).
std::size_t event_frame_bytes(std::uint64_t request_id, std::size_t encoded_event_bytes, std::uint64_t dropped);

/// Decodes one frame's payload; throws FrameError(NOT_AN_ENVELOPE) when the bytes are not an Envelope.
wire::Envelope decode_envelope(std::string_view payload);

/// Splits a byte stream into frame payloads. Feed it what the socket gave; take frames while it has them.
class FrameDecoder {
 public:
  explicit FrameDecoder(std::uint32_t max_frame_bytes = kDefaultMaxFrameBytes) : max_frame_bytes_(max_frame_bytes) {}
  void feed(const char* data, std::size_t size) { buffer_.append(data, size); }
  /// A new limit for the length prefixes still to come (a connection's limit rises once it has said Hello).
  void set_max_frame_bytes(std::uint32_t max_frame_bytes) { max_frame_bytes_ = max_frame_bytes; }
  /// The next complete payload, if one is buffered. Throws FrameError(FRAME_TOO_LARGE) as soon as a
  /// length prefix over the limit arrives (the stream cannot be trusted after that).
  std::optional<std::string> next();
  /// Bytes of an unfinished frame are buffered: the stream ending now would truncate a frame.
  bool mid_frame() const { return consumed_ < buffer_.size(); }
  /// Bytes the frame being received still needs (the prefix first), so a reader can size its next read.
  std::size_t wanted() const;

 private:
  std::uint32_t max_frame_bytes_;
  std::string buffer_;
  std::size_t consumed_ = 0;
};

/// Run-length encoding of occupancy cells for MapSnapshot.cells_rle: (varint run, int8 value) pairs.
std::string encode_cells_rle(const std::vector<std::int8_t>& cells);
/// Throws std::invalid_argument on a malformed encoding or when it does not hold exactly `count` cells.
std::vector<std::int8_t> decode_cells_rle(std::string_view rle, std::size_t count);

/// The name of an Envelope's body ("hello", "start_trial", ...), or "none".
std::string body_name(const wire::Envelope& envelope);

}  // namespace vemx::proto
