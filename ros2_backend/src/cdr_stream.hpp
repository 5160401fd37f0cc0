#pragma once
// A ROS 2 message's CDR without a DDS participant: Cyclone's own stream serializer (dds_stream_write, the
// one dds_write runs through a sertype) driven by the idlc descriptor's ops. What a recording stores: the
// same payload a vemx writer puts on the wire (cdr.hpp's Serializer, checked against it in the tests),
// without Cyclone's padding to a multiple of 4, as rmw_cyclonedds_cpp's own serializer writes it.

#include <dds/dds.h>

#include <cstdint>
#include <cstdlib>
#include <memory>
#include <span>
#include <stdexcept>
#include <vector>

namespace vemx::ros2::cdr {

/// Bytes that are not a CDR encoding of the type (truncated, a length past the end, not CDR_LE or CDR_BE).
class CdrError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The encapsulation header (CDR_LE: 00 01 00 00) and the XCDR1 payload of `sample`, a sample of `type`.
std::vector<std::uint8_t> encode(const dds_topic_descriptor_t& type, const void* sample);

/// encode() into buffers of its own, kept from one message to the next: a recorder's steady state allocates
/// nothing (a fresh buffer per message, a map's hundreds of kilobytes every second, fragments the heap).
class Encoder {
 public:
  Encoder();
  ~Encoder();
  Encoder(const Encoder&) = delete;
  Encoder& operator=(const Encoder&) = delete;
  /// The header and payload of `sample`, valid until the next call.
  std::span<const std::uint8_t> encode(const dds_topic_descriptor_t& type, const void* sample);

 private:
  struct Stream;
  std::unique_ptr<Stream> stream_;
  std::vector<std::uint8_t> bytes_;
};

/// A sample of `type` read from `bytes` (CDR_LE or CDR_BE, plain CDR as ROS 2 peers send it), checked by
/// Cyclone's normaliser first (every length within the bytes); throws CdrError. Free it with free_decoded.
void* decode(const dds_topic_descriptor_t& type, std::span<const std::uint8_t> bytes);
void free_decoded(const dds_topic_descriptor_t& type, void* sample);

/// A decoded sample of T, owning what Cyclone allocated inside it (strings, sequences).
template <typename T>
class Decoded {
 public:
  Decoded(const dds_topic_descriptor_t& type, std::span<const std::uint8_t> bytes) : sample_(static_cast<T*>(decode(type, bytes)), Free{&type}) {}
  const T& operator*() const { return *sample_; }
  const T* operator->() const { return sample_.get(); }

 private:
  struct Free {
    const dds_topic_descriptor_t* type;
    void operator()(T* p) const { free_decoded(*type, p); }
  };
  std::unique_ptr<T, Free> sample_;
};

}  // namespace vemx::ros2::cdr
