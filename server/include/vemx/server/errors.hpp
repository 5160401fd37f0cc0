#pragma once
// A refused request: the protocol's error code and a message naming the field and the reason.

#include <stdexcept>
#include <string>

#include "vemx.pb.h"

namespace vemx::server {

class ServerError : public std::runtime_error {
 public:
  ServerError(wire::ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  wire::ErrorCode code() const { return code_; }

 private:
  wire::ErrorCode code_;
};

}  // namespace vemx::server
