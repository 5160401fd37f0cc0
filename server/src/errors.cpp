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
  if (is<Internal>(e)) return wire::INTERNAL;
  if (is<IncompatibleModel>(e)) return wire::INCOMPATIBLE_MODEL;  // before its base, InvalidArgument
  if (is<std::invalid_argument>(e)) return wire::INVALID_ARGUMENT;
  if (is<NotFound>(e)) return wire::NOT_FOUND;
  if (is<FailedPrecondition>(e)) return wire::FAILED_PRECONDITION;
  return wire::INTERNAL;
}

FieldAndReason field_and_reason(const std::exception& failure, std::string_view fallback_field) {
  if (const auto* typed = dynamic_cast<const InvalidArgument*>(&failure)) return {typed->field(), typed->reason()};
  const std::string what = failure.what();
  const auto colon = what.find(": ");
  // A field is one word of a dotted path: no spaces in it.
  if (colon == std::string::npos || colon == 0 || what.find(' ') < colon) return {std::string(fallback_field), what};
  return {what.substr(0, colon), what.substr(colon + 2)};
}

}  // namespace vemx::server
