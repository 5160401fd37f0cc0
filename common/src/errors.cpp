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

template <typename Base>
FieldError<Base>::FieldError(std::string_view field, std::string_view reason) : Base(join(field, reason)), field_(field), reason_(reason) {}

template class FieldError<std::invalid_argument>;
template class FieldError<std::runtime_error>;

}  // namespace vemx
