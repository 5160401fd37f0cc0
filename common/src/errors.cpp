#include "vemx/common/errors.hpp"

namespace vemx {

namespace {
std::string join(std::string_view field, std::string_view reason) {
  std::string text(field);
  text += ": ";
  text += reason;
  return text;
}
}  // namespace

InvalidArgument::InvalidArgument(std::string_view field, std::string_view reason)
    : std::invalid_argument(join(field, reason)), field_(field), reason_(reason) {}

NotFound::NotFound(std::string_view field, std::string_view reason) : std::runtime_error(join(field, reason)), field_(field), reason_(reason) {}

}  // namespace vemx
