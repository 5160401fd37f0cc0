#include "vemx/memory/checkpoint.hpp"

#include "vemx/common/errors.hpp"

namespace vemx::memory {

void validate(const ConvLstmConfig& c) {
  fields::check(c);
  require(c.size % 8 == 0, "size", "must be a multiple of 8");
}

void validate(const CodeConvLstmConfig& c) {
  fields::check(c);
  require(c.size % 8 == 0, "size", "must be a multiple of 8");
}

void validate(const VaeConfig& c) {
  fields::check(c);
  require(c.size % 16 == 0, "size", "must be a multiple of 16");
}

}  // namespace vemx::memory
