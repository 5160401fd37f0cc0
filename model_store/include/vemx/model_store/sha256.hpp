#pragma once
// SHA-256 (FIPS 180-4) by OpenSSL, for content-addressing checkpoints.

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>

namespace vemx::model_store {

/// Lower-case hex digest of the bytes.
std::string sha256_hex(const void* data, std::size_t size);
/// Lower-case hex digest of a file's bytes, read in pieces; throws std::runtime_error when it cannot be read.
std::string sha256_file_hex(const std::filesystem::path& file);

/// A digest fed in pieces (an upload's chunks as they arrive).
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(Sha256&&) noexcept;
  Sha256& operator=(Sha256&&) noexcept;
  void update(const void* data, std::size_t size);
  /// The digest of everything fed so far, in lower-case hex; the hasher is then empty again.
  std::string hex_digest();

 private:
  struct Context;
  std::unique_ptr<Context> context_;
};

}  // namespace vemx::model_store
