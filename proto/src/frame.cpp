#include "vemx/proto/frame.hpp"

namespace vemx::proto {

std::string encode_frame(const wire::Envelope& envelope, std::uint32_t max_frame_bytes) {
  const std::size_t size = envelope.ByteSizeLong();
  if (size > max_frame_bytes)
    throw FrameError(wire::FRAME_TOO_LARGE, "frame: " + std::to_string(size) + " bytes, the limit is " + std::to_string(max_frame_bytes));
  std::string frame(kLengthPrefixBytes + size, '\0');
  for (std::size_t i = 0; i < kLengthPrefixBytes; ++i) frame[i] = char((size >> (8 * (3 - i))) & 0xff);
  envelope.SerializeWithCachedSizesToArray(reinterpret_cast<std::uint8_t*>(frame.data() + kLengthPrefixBytes));
  return frame;
}

namespace {
void put_varint(std::string& out, std::uint64_t v) {
  while (v >= 0x80) {
    out.push_back(char((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out.push_back(char(v));
}
std::size_t varint_bytes(std::uint64_t v) {
  std::size_t n = 1;
  while (v >= 0x80) v >>= 7, ++n;
  return n;
}
}  // namespace

std::size_t event_frame_bytes(std::uint64_t request_id, std::size_t encoded_event_bytes, std::uint64_t dropped) {
  const std::size_t event_size = encoded_event_bytes + (dropped ? 1 + varint_bytes(dropped) : 0);
  const std::size_t field = varint_bytes((std::uint64_t(wire::Envelope::kEventFieldNumber) << 3) | 2);
  return (request_id ? 1 + varint_bytes(request_id) : 0) + field + varint_bytes(event_size) + event_size;
}

std::string encode_event_frame(std::uint64_t request_id, std::string_view encoded_event, std::uint64_t dropped, std::uint32_t max_frame_bytes) {
  // TrialEvent.dropped is field 4 (varint); Envelope.request_id field 1 (varint), Envelope.event field 44 (bytes).
  std::string dropped_field;
  if (dropped) {
    dropped_field.push_back(char(4 << 3));
    put_varint(dropped_field, dropped);
  }
  const std::size_t event_size = encoded_event.size() + dropped_field.size();
  std::string body;
  body.reserve(event_size + 24);
  if (request_id) {
    body.push_back(char(1 << 3));
    put_varint(body, request_id);
  }
  put_varint(body, (std::uint64_t(wire::Envelope::kEventFieldNumber) << 3) | 2);
  put_varint(body, event_size);
  const std::size_t size = event_frame_bytes(request_id, encoded_event.size(), dropped);  // body.size() + event_size
  if (size > max_frame_bytes)
    throw FrameError(wire::FRAME_TOO_LARGE, "frame: " + std::to_string(size) + " bytes, the limit is " + std::to_string(max_frame_bytes));
  std::string frame(kLengthPrefixBytes, '\0');
  for (std::size_t i = 0; i < kLengthPrefixBytes; ++i) frame[i] = char((size >> (8 * (3 - i))) & 0xff);
  frame.reserve(kLengthPrefixBytes + size);
  frame += body;
  frame.append(encoded_event.data(), encoded_event.size());
  frame += dropped_field;
  return frame;
}

wire::Envelope decode_envelope(std::string_view payload) {
  wire::Envelope envelope;
  if (!envelope.ParseFromArray(payload.data(), int(payload.size())))
    throw FrameError(wire::NOT_AN_ENVELOPE, "frame: " + std::to_string(payload.size()) + " bytes that do not decode as an Envelope");
  return envelope;
}

namespace {
std::uint32_t read_length(const std::string& buffer, std::size_t at) {
  std::uint32_t length = 0;
  for (std::size_t i = 0; i < kLengthPrefixBytes; ++i) length = (length << 8) | std::uint8_t(buffer[at + i]);
  return length;
}
}  // namespace

std::optional<std::string> FrameDecoder::next() {
  const std::size_t available = buffer_.size() - consumed_;
  if (available < kLengthPrefixBytes) return std::nullopt;
  const std::uint32_t length = read_length(buffer_, consumed_);
  if (length > max_frame_bytes_)
    throw FrameError(wire::FRAME_TOO_LARGE,
                     "frame: a length prefix of " + std::to_string(length) + " bytes, the limit is " + std::to_string(max_frame_bytes_));
  if (available < kLengthPrefixBytes + length) return std::nullopt;
  std::string payload = buffer_.substr(consumed_ + kLengthPrefixBytes, length);
  consumed_ += kLengthPrefixBytes + length;
  // Compact once the consumed prefix dominates, so the buffer does not grow with the connection's age.
  if (consumed_ == buffer_.size()) {
    buffer_.clear();
    consumed_ = 0;
  } else if (consumed_ > (1u << 16) && consumed_ > buffer_.size() / 2) {
    buffer_.erase(0, consumed_);
    consumed_ = 0;
  }
  return payload;
}

std::size_t FrameDecoder::wanted() const {
  const std::size_t available = buffer_.size() - consumed_;
  if (available < kLengthPrefixBytes) return kLengthPrefixBytes - available;
  const std::size_t length = read_length(buffer_, consumed_);
  return length > max_frame_bytes_ ? 0 : kLengthPrefixBytes + length - available;
}

std::string encode_cells_rle(const std::vector<std::int8_t>& cells) {
  std::string out;
  for (std::size_t i = 0; i < cells.size();) {
    std::size_t run = 1;
    while (i + run < cells.size() && cells[i + run] == cells[i]) ++run;
    for (std::size_t v = run;; v >>= 7) {
      if (v < 0x80) {
        out.push_back(char(v));
        break;
      }
      out.push_back(char((v & 0x7f) | 0x80));
    }
    out.push_back(char(cells[i]));
    i += run;
  }
  return out;
}

std::vector<std::int8_t> decode_cells_rle(std::string_view rle, std::size_t count) {
  std::vector<std::int8_t> cells;
  cells.reserve(count);
  std::size_t i = 0;
  while (i < rle.size()) {
    std::uint64_t run = 0;
    int shift = 0;
    for (;;) {
      if (i >= rle.size() || shift > 56) throw std::invalid_argument("cells_rle: a run length is cut off or too long");
      const auto byte = std::uint8_t(rle[i++]);
      run |= std::uint64_t(byte & 0x7f) << shift;
      shift += 7;
      if (!(byte & 0x80)) break;
    }
    if (i >= rle.size()) throw std::invalid_argument("cells_rle: a run has no value");
    if (run == 0 || run > count - cells.size()) throw std::invalid_argument("cells_rle: runs do not add up to width x height");
    cells.insert(cells.end(), std::size_t(run), std::int8_t(rle[i++]));
  }
  if (cells.size() != count)
    throw std::invalid_argument("cells_rle: " + std::to_string(cells.size()) + " cells, width x height is " + std::to_string(count));
  return cells;
}

std::string body_name(const wire::Envelope& envelope) {
  if (envelope.body_case() == wire::Envelope::BODY_NOT_SET) return "none";
  const auto* field = wire::Envelope::descriptor()->FindFieldByNumber(int(envelope.body_case()));
  return field ? field->name() : "field " + std::to_string(int(envelope.body_case()));
}

}  // namespace vemx::proto
