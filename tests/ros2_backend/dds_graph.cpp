// The ROS 2 graph as a DDS graph tool sees it, without ROS: Cyclone's built-in discovery topics
// (DCPSPublication, DCPSSubscription) read for SECONDS, and every user endpoint (topics rt/, service
// requests rq/ and replies rr/) of the other participants printed once as a JSON line:
//   {"endpoint": "writer", "topic": "rq/navigate_to_pose/_action/send_goalRequest",
//    "type": "nav2_msgs::action::dds_::NavigateToPose_SendGoal_Request_", "reliable": true,
//    "transient_local": false, "history_depth": 10, "user_data": "clientid= 1.f.7d...;"}
// Usage: dds_graph DOMAIN SECONDS

#include <dds/dds.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>

namespace {

nlohmann::json describe(const dds_builtintopic_endpoint_t& e, const char* kind) {
  dds_reliability_kind_t reliability = DDS_RELIABILITY_BEST_EFFORT;
  dds_duration_t blocking = 0;
  dds_durability_kind_t durability = DDS_DURABILITY_VOLATILE;
  dds_history_kind_t history = DDS_HISTORY_KEEP_LAST;
  int32_t depth = 0;
  void* user_data = nullptr;
  size_t user_data_size = 0;
  dds_qget_reliability(e.qos, &reliability, &blocking);
  dds_qget_durability(e.qos, &durability);
  dds_qget_history(e.qos, &history, &depth);
  dds_qget_userdata(e.qos, &user_data, &user_data_size);
  nlohmann::json j = {{"endpoint", kind},
                      {"topic", e.topic_name},
                      {"type", e.type_name},
                      {"reliable", reliability == DDS_RELIABILITY_RELIABLE},
                      {"transient_local", durability == DDS_DURABILITY_TRANSIENT_LOCAL},
                      {"history_depth", history == DDS_HISTORY_KEEP_LAST ? depth : -1},
                      {"user_data", std::string(static_cast<const char*>(user_data), user_data_size)}};
  dds_free(user_data);
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: dds_graph DOMAIN SECONDS\n");
    return 2;
  }
  const dds_entity_t participant = dds_create_participant(dds_domainid_t(std::atoi(argv[1])), nullptr, nullptr);
  if (participant < 0) return 1;
  const dds_entity_t publications = dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
  const dds_entity_t subscriptions = dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr);
  std::set<std::string> printed;
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(std::atof(argv[2]));
  while (std::chrono::steady_clock::now() < until) {
    for (const auto& [reader, kind] : {std::pair{publications, "writer"}, std::pair{subscriptions, "reader"}}) {
      void* samples[16] = {};
      dds_sample_info_t infos[16];
      const dds_return_t n = dds_take(reader, samples, infos, 16, 16);
      for (dds_return_t i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const auto& e = *static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
        const std::string topic = e.topic_name;
        if (topic.rfind("rt/", 0) != 0 && topic.rfind("rq/", 0) != 0 && topic.rfind("rr/", 0) != 0) continue;
        const std::string line = describe(e, kind).dump();
        if (printed.insert(line).second) std::printf("%s\n", line.c_str());
      }
      if (n > 0) dds_return_loan(reader, samples, n);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::fflush(stdout);
  dds_delete(participant);
  return 0;
}
