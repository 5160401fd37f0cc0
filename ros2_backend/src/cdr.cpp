#include "cdr.hpp"

#include <dds/ddsi/ddsi_serdata.h>
#include <dds/ddsi/ddsi_sertype.h>
#include <dds/ddsrt/process.h>

#include <algorithm>
#include <chrono>
#include <thread>

namespace vemx::ros2::cdr {

namespace {

/// A serdata reference, dropped when it goes.
struct SerdataRef {
  ddsi_serdata* d = nullptr;
  SerdataRef() = default;
  explicit SerdataRef(ddsi_serdata* s) : d(s) {}
  SerdataRef(const SerdataRef&) = delete;
  SerdataRef& operator=(const SerdataRef&) = delete;
  ~SerdataRef() {
    if (d) ddsi_serdata_unref(d);
  }
};

std::vector<std::uint8_t> bytes_of(const ddsi_serdata* d) {
  std::vector<std::uint8_t> bytes(ddsi_serdata_size(d));
  ddsi_serdata_to_ser(d, 0, bytes.size(), bytes.data());
  return bytes;
}

/// A sample of `descriptor`'s type with everything zero: empty strings and sequences.
struct ZeroSample {
  explicit ZeroSample(const dds_topic_descriptor_t& d) : descriptor(d), sample(dds_alloc(d.m_size)) {}
  ~ZeroSample() { dds_sample_free(sample, &descriptor, DDS_FREE_ALL); }
  const dds_topic_descriptor_t& descriptor;
  void* sample;
};

}  // namespace

Serializer::Serializer(dds::Participant& participant, const dds_topic_descriptor_t& descriptor) : descriptor_(descriptor) {
  std::string topic = std::string("vemx/cdr/") + descriptor.m_typename;  // a topic name has no ':'
  std::replace(topic.begin(), topic.end(), ':', '_');
  const dds_entity_t t = participant.topic(descriptor, topic);
  dds_qos_t* q = dds::make_qos(dds::Qos{true, false, 1});
  // A partition of this serializer's own: its endpoints match each other, no one else's.
  const std::string partition = "vemx-cdr-" + std::to_string(ddsrt_getpid()) + "-" + std::to_string(reinterpret_cast<std::uintptr_t>(this));
  dds_qset_partition1(q, partition.c_str());
  const dds_entity_t w = dds_create_writer(participant.id(), t, q, nullptr);
  const dds_entity_t r = dds_create_reader(participant.id(), t, q, nullptr);
  dds_delete_qos(q);
  writer_ = dds::Entity(dds::checked(w, "dds_create_writer"));
  reader_ = dds::Entity(dds::checked(r, "dds_create_reader"));

  const ZeroSample zero(descriptor);
  if (const dds_return_t rc = dds_write(writer_.id(), zero.sample); rc < 0) throw dds::DdsError("dds_write " + topic, rc);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  SerdataRef taken;
  for (;;) {
    dds_sample_info_t info;
    const dds_return_t n = dds_takecdr(reader_.id(), &taken.d, 1, &info, 0);
    if (n < 0) throw dds::DdsError("dds_takecdr " + topic, n);
    if (n == 1) break;
    if (std::chrono::steady_clock::now() > deadline) throw std::runtime_error("cdr: the sample written on " + topic + " never arrived");
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  // The sertype that read the writer's bytes must make those bytes of the same sample, in plain CDR.
  const std::vector<std::uint8_t> sent = bytes_of(taken.d);
  const SerdataRef made(ddsi_serdata_from_sample(taken.d->type, SDK_DATA, zero.sample));
  if (!made.d || bytes_of(made.d) != sent)
    throw std::runtime_error(std::string("cdr: a writer of ") + descriptor.m_typename + " sends other bytes than its sertype makes");
  if (sent.size() < 4 || sent[0] != 0x00 || sent[1] != (DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN ? 0x01 : 0x00))
    throw std::runtime_error(std::string("cdr: a writer of ") + descriptor.m_typename + " does not send plain CDR (XCDR1)");
  type_ = ddsi_sertype_ref(taken.d->type);
}

Serializer::~Serializer() {
  if (type_) ddsi_sertype_unref(type_);
}

std::vector<std::uint8_t> Serializer::to_cdr(const void* sample) const {
  const SerdataRef d(ddsi_serdata_from_sample(type_, SDK_DATA, sample));
  if (!d.d) throw CdrError(std::string("cdr: Cyclone could not serialize a ") + descriptor_.m_typename);
  std::vector<std::uint8_t> bytes = bytes_of(d.d);
  if (bytes.size() < 4 || bytes[0] != 0x00 || bytes[1] != (DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN ? 0x01 : 0x00))
    throw CdrError(std::string("cdr: Cyclone's bytes for ") + descriptor_.m_typename + " are not plain CDR (XCDR1)");
  return bytes;
}

void* Serializer::from_cdr(std::span<const std::uint8_t> bytes) const {
  // CDR_BE (00 00) or CDR_LE (00 01): what a ROS 2 peer sends. Cyclone would read XCDR2 too, which no ROS 2
  // peer speaks: refused here so that a recording holds one encoding.
  if (bytes.size() < 4 || bytes[0] != 0x00 || bytes[1] > 0x01)
    throw CdrError(std::string("cdr: not a plain CDR (CDR_LE or CDR_BE) encapsulation of ") + descriptor_.m_typename);
  ddsrt_iovec_t iov;
  iov.iov_base = const_cast<std::uint8_t*>(bytes.data());
  iov.iov_len = static_cast<decltype(iov.iov_len)>(bytes.size());
  const SerdataRef d(ddsi_serdata_from_ser_iov(type_, SDK_DATA, 1, &iov, bytes.size()));
  if (!d.d) throw CdrError(std::string("cdr: ") + std::to_string(bytes.size()) + " bytes that are not a " + descriptor_.m_typename);
  void* sample = dds_alloc(descriptor_.m_size);
  if (!ddsi_serdata_to_sample(d.d, sample, nullptr, nullptr)) {
    dds_sample_free(sample, &descriptor_, DDS_FREE_ALL);
    throw CdrError(std::string("cdr: Cyclone could not read a ") + descriptor_.m_typename);
  }
  return sample;
}

void Serializer::free_sample(void* sample) const { dds_sample_free(sample, &descriptor_, DDS_FREE_ALL); }

RawReader::RawReader(dds::Participant& participant, const dds_topic_descriptor_t& descriptor, const std::string& topic, const dds::Qos& qos) {
  dds_qos_t* q = dds::make_qos(qos);
  const dds_entity_t r = dds_create_reader(participant.id(), participant.topic(descriptor, topic), q, nullptr);
  dds_delete_qos(q);
  reader_ = dds::Entity(dds::checked(r, "dds_create_reader"));
}

std::vector<std::vector<std::uint8_t>> RawReader::take() {
  std::vector<std::vector<std::uint8_t>> out;
  for (;;) {
    ddsi_serdata* d = nullptr;
    dds_sample_info_t info;
    const dds_return_t n = dds_takecdr(reader_.id(), &d, 1, &info, 0);
    if (n < 0) throw dds::DdsError("dds_takecdr", n);
    if (n == 0) break;
    const SerdataRef taken(d);
    if (info.valid_data) out.push_back(bytes_of(d));
  }
  return out;
}

std::uint32_t RawReader::matched_writers() const {
  dds_subscription_matched_status_t s{};
  dds_get_subscription_matched_status(reader_.id(), &s);
  return s.current_count;
}

}  // namespace vemx::ros2::cdr
