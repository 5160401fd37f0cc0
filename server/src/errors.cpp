#include "vemx/server/errors.hpp"

#include "vemx/proto/frame.hpp"

namespace vemx::server {

namespace {
template <typename T>
bool is(const std::exception& e) {
  return dynamic_cast<const T*>(&e) != nullptr;
}
}  // namespace

wire::ErrorCode wire_code(const std::exception& e) noexcept {
  if (const auto* frame = dynamic_cast<const proto::FrameError*>(&e)) return frame->code();
  if (is<UnknownMessage>(e)) return wire::UNKNOWN_MESSAGE;
  if (is<VersionMismatch>(e)) return wire::VERSION_MISMATCH;
  if (is<HelloRequired>(e)) return wire::HELLO_REQUIRED;
  if (is<Unauthenticated>(e)) return wire::UNAUTHENTICATED;
  if (is<ChecksumMismatch>(e)) return wire::CHECKSUM_MISMATCH;
  if (is<QueueFull>(e)) return wire::QUEUE_FULL;
  if (is<ShuttingDown>(e)) return wire::SHUTTING_DOWN;
  if (is<AlreadyExists>(e)) return wire::ALREADY_EXISTS;
  if (is<Internal>(e)) return wire::INTERNAL;
  if (is<IncompatibleModel>(e)) return wire::INCOMPATIBLE_MODEL;  // before its base, InvalidArgument
  if (is<std::invalid_argument>(e)) return wire::INVALID_ARGUMENT;
  if (is<NotFound>(e)) return wire::NOT_FOUND;
  if (is<FailedPrecondition>(e)) return wire::FAILED_PRECONDITION;
  return wire::INTERNAL;
}

}  // namespace vemx::server
