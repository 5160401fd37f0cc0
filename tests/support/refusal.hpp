#pragma once
// What a call refuses with: the message of the std::invalid_argument it throws, or "accepted".

#include <functional>
#include <stdexcept>
#include <string>

namespace vemx::test {

inline std::string refusal(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

}  // namespace vemx::test
