// libFuzzer target: the frame decoder fed a byte stream in arbitrary pieces, and the Envelopes it yields.
// Invariants: the pieces do not change what is decoded (the same payloads, or the same FRAME_TOO_LARGE at
// the same point), no payload exceeds the limit, and a payload that parses as an Envelope re-encodes into
// a frame that decodes to the same message.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "vemx/proto/frame.hpp"

using namespace vemx;

namespace {

constexpr std::uint32_t kLimit = 64 * 1024;  // the server's limit before Hello: the fuzzer reaches it

struct Decoded {
  std::vector<std::string> payloads;
  bool too_large = false;
};

Decoded decode(const std::uint8_t* data, std::size_t size, std::size_t piece) {
  proto::FrameDecoder decoder(kLimit);
  Decoded out;
  try {
    for (std::size_t at = 0; at < size; at += piece) {
      decoder.feed(reinterpret_cast<const char*>(data) + at, std::min(piece, size - at));
      while (auto payload = decoder.next()) out.payloads.push_back(std::move(*payload));
    }
  } catch (const proto::FrameError& e) {
    if (e.code() != wire::FRAME_TOO_LARGE) std::abort();
    out.too_large = true;
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t piece = 1 + data[0] % 7;  // the first byte picks how the stream is cut
  const Decoded whole = decode(data + 1, size - 1, size), cut = decode(data + 1, size - 1, piece);
  if (whole.payloads != cut.payloads || whole.too_large != cut.too_large) std::abort();
  for (const std::string& payload : whole.payloads) {
    if (payload.size() > kLimit) std::abort();
    wire::Envelope envelope;
    try {
      envelope = proto::decode_envelope(payload);
    } catch (const proto::FrameError& e) {
      if (e.code() != wire::NOT_AN_ENVELOPE) std::abort();
      continue;
    }
    const std::string frame = proto::encode_frame(envelope, 1u << 30);
    proto::FrameDecoder again;
    again.feed(frame.data(), frame.size());
    const auto back = again.next();
    if (!back || proto::decode_envelope(*back).SerializeAsString() != envelope.SerializeAsString()) std::abort();
  }
  return 0;
}
