#pragma once
// SHA-256 (FIPS 180-4), for content-addressing checkpoints.

#include <cstddef>
#include <string>

namespace vemx::model_store {

/// Lower-case hex digest of the bytes.
std::string sha256_hex(const void* data, std::size_t size);

}  // namespace vemx::model_store
