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
  if (const auto* own = dynamic_cast<const ProtocolError*>(&e)) return own->code();
  if (is<IncompatibleModel>(e)) return wire::INCOMPATIBLE_MODEL;  // before its base, InvalidArgument
  if (is<std::invalid_argument>(e)) return wire::INVALID_ARGUMENT;
  if (is<NotFound>(e)) return wire::NOT_FOUND;
  if (is<FailedPrecondition>(e)) return wire::FAILED_PRECONDITION;
  return wire::INTERNAL;
}

}  // namespace vemx::server
