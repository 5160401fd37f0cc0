#pragma once
// The CDR bytes of a ROS 2 message as Cyclone DDS puts them on the wire, and a message from such bytes, by
// Cyclone's own serializer (plain CDR, XCDR1, as every writer here is made: dds::make_qos). The bytes start
// with the 4-byte encapsulation header (CDR_LE: 00 01 00 00), and are what rmw_cyclonedds_cpp peers send
// and expect and what an MCAP of ROS 2 messages (message encoding "cdr") stores. Cyclone's serializer pads
// the payload with zeros to a multiple of 4 and counts the padding in the header's last byte (DDS-XTypes
// 1.3); readers ignore both, and rmw_cyclonedds_cpp's own serializer does neither.
//
// Cyclone 0.10 has no call that hands out a topic's sertype, so a Serializer learns it as a reader does: a
// writer and a reader of a private topic ("vemx/cdr/" + the type's name, not a ROS topic, in a partition of
// its own) on the caller's participant; one zero sample written at construction and taken with
// dds_takecdr. The serdata taken holds the writer's bytes and the sertype that reads them; the construction
// fails unless that sertype makes the same bytes of the sample as the writer did. Encoding then makes a
// serdata from the sample (what dds_write does), decoding a serdata from the bytes (what the receive path
// does, checking them) and reads it into a sample.

#include <dds/dds.h>

#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "cdr_stream.hpp"
#include "dds.hpp"

struct ddsi_sertype;

namespace vemx::ros2::cdr {

/// Cyclone's serializer for one idlc type, untyped; Codec<T> is the typed face. Must not outlive the
/// participant it was made on.
class Serializer {
 public:
  Serializer(dds::Participant& participant, const dds_topic_descriptor_t& descriptor);
  ~Serializer();
  Serializer(const Serializer&) = delete;
  Serializer& operator=(const Serializer&) = delete;

  /// The encapsulation header and the CDR payload of `sample` (a sample of this type).
  std::vector<std::uint8_t> to_cdr(const void* sample) const;
  /// A new sample of this type from `bytes`, allocated by Cyclone (free it with free_sample); throws CdrError.
  void* from_cdr(std::span<const std::uint8_t> bytes) const;
  /// Frees a sample from_cdr made, with everything it points to.
  void free_sample(void* sample) const;
  const dds_topic_descriptor_t& descriptor() const { return descriptor_; }

 private:
  const dds_topic_descriptor_t& descriptor_;
  dds::Entity writer_, reader_;   // the private topic's endpoints, kept while type_ is in use
  ddsi_sertype* type_ = nullptr;  // a reference of our own
};

/// A sample of T decoded from CDR, owning what Cyclone allocated for it (strings, sequences).
template <typename T>
class Sample {
 public:
  Sample(const Serializer& s, void* sample) : sample_(static_cast<T*>(sample), Free{&s}) {}
  const T& operator*() const { return *sample_; }
  const T* operator->() const { return sample_.get(); }
  const T* get() const { return sample_.get(); }

 private:
  struct Free {
    const Serializer* serializer;
    void operator()(T* p) const { serializer->free_sample(p); }
  };
  std::unique_ptr<T, Free> sample_;
};

/// CDR of T (an idlc-generated struct) with its descriptor, e.g.
///   cdr::Codec<msg::LaserScan> scans(participant, sensor_msgs_msg_dds__LaserScan__desc);
///   std::vector<std::uint8_t> bytes = scans.to_cdr(scan);
///   cdr::Sample<msg::LaserScan> back = scans.from_cdr(bytes);
template <typename T>
class Codec {
 public:
  /// Throws std::invalid_argument when `descriptor` is not T's.
  Codec(dds::Participant& participant, const dds_topic_descriptor_t& descriptor) : serializer_(participant, checked(descriptor)) {}
  std::vector<std::uint8_t> to_cdr(const T& sample) const { return serializer_.to_cdr(&sample); }
  /// Throws CdrError for bytes that are not a T.
  Sample<T> from_cdr(std::span<const std::uint8_t> bytes) const { return Sample<T>(serializer_, serializer_.from_cdr(bytes)); }
  /// The type's name as DDS knows it ("sensor_msgs::msg::dds_::LaserScan_").
  std::string type_name() const { return serializer_.descriptor().m_typename; }

 private:
  static const dds_topic_descriptor_t& checked(const dds_topic_descriptor_t& d) {
    if (d.m_size != sizeof(T) || d.m_align != alignof(T))
      throw std::invalid_argument(std::string("cdr: ") + d.m_typename + " is not the codec's type");
    return d;
  }
  Serializer serializer_;
};

/// A reader of one topic that hands out each sample as the CDR bytes it arrived in (dds_takecdr): what a
/// recorder stores, and what a test compares with what a writer meant to send.
class RawReader {
 public:
  RawReader(dds::Participant& participant, const dds_topic_descriptor_t& descriptor, const std::string& topic, const dds::Qos& qos);
  /// The bytes of every sample waiting, oldest first (disposals and other sample-less notices skipped).
  std::vector<std::vector<std::uint8_t>> take();
  /// How many writers match this reader now.
  std::uint32_t matched_writers() const;

 private:
  dds::Entity reader_;
};

}  // namespace vemx::ros2::cdr
