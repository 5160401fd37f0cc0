#include "dds.hpp"

#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "vemx/common/errors.hpp"

namespace vemx::ros2 {

int resolve_domain_id(int configured) {
  if (configured >= 0) return configured;
  const char* env = std::getenv("ROS_DOMAIN_ID");
  if (env == nullptr || *env == '\0') return 0;
  int id = -1;
  const auto [end, ec] = std::from_chars(env, env + std::strlen(env), id);
  if (ec != std::errc() || *end != '\0' || id < 0 || id > 232)
    throw InvalidArgument("ROS_DOMAIN_ID", std::string("'") + env + "' is not a domain id in [0, 232]");
  return id;
}

}  // namespace vemx::ros2

namespace vemx::ros2::dds {

Participant::Participant(int domain_id) : domain_(resolve_domain_id(domain_id)) {
  participant_ = Entity(checked(dds_create_participant(dds_domainid_t(domain_), nullptr, nullptr), "dds_create_participant"));
}

dds_entity_t Participant::topic(const dds_topic_descriptor_t& descriptor, const std::string& name) {
  if (const auto it = topics_.find(name); it != topics_.end()) return it->second;
  const dds_entity_t t = checked(dds_create_topic(participant_.id(), &descriptor, name.c_str(), nullptr, nullptr), "dds_create_topic");
  topics_.emplace(name, t);
  return t;
}

std::string Participant::next_service_id(const char* role) {
  dds_guid_t guid{};
  checked(dds_get_guid(participant_.id(), &guid), "dds_get_guid");
  std::uint8_t id[16];
  std::memcpy(id, guid.v, 12);
  const std::uint32_t n = ++service_ids_;
  for (int i = 0; i < 4; ++i) id[12 + i] = std::uint8_t(n >> (24 - 8 * i));  // big-endian, as rmw writes it
  std::string text = std::string(role) + "=";
  char byte[4];
  for (int i = 0; i < 16; ++i) {
    std::snprintf(byte, sizeof byte, i == 0 ? "%2x" : ".%x", id[i]);
    text += byte;
  }
  return text + ";";
}

dds_qos_t* make_qos(const Qos& qos, const std::string& user_data) {
  dds_qos_t* q = dds_create_qos();
  if (!user_data.empty()) dds_qset_userdata(q, user_data.data(), user_data.size());
  dds_qset_reliability(q, qos.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT, DDS_MSECS(100));
  dds_qset_durability(q, qos.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, qos.depth);
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(q, 1, &xcdr1);
  return q;
}

}  // namespace vemx::ros2::dds
