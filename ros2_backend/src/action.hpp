#pragma once
// A ROS 2 action on plain DDS, as rcl_action names it and rmw_cyclonedds_cpp puts it on the wire: three
// services (send_goal, get_result, cancel_goal: request and reply topics, each sample after the request
// header) and two topics (feedback; status, transient local). Shared by vemx's NavigateToPose client and the
// emulator's server. Internal to ros2_backend.

#include <array>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <type_traits>

#include "dds.hpp"
#include "messages.hpp"

namespace vemx::ros2::action {

/// action_msgs/GoalStatus's values, and their names (for logs).
enum Status : std::int8_t { kUnknown = 0, kAccepted = 1, kExecuting = 2, kCanceling = 3, kSucceeded = 4, kCanceled = 5, kAborted = 6 };
inline const char* status_name(std::int8_t status) {
  static constexpr const char* kNames[] = {"unknown", "accepted", "executing", "canceling", "succeeded", "canceled", "aborted"};
  return status >= 0 && status <= kAborted ? kNames[status] : "unknown";
}
/// action_msgs/srv/CancelGoal's return codes.
enum CancelCode : std::int8_t { kCancelNone = 0, kCancelRejected = 1, kCancelUnknownGoal = 2, kCancelGoalTerminated = 3 };

/// rclcpp's QoS: the services' (rmw_qos_profile_services_default) and feedback's (rmw_qos_profile_default):
/// reliable, volatile, keep last 10; status (rcl_action_qos_profile_status_default): reliable, transient
/// local, keep last 1.
inline constexpr dds::Qos kServiceQos{true, false, 10};
inline constexpr dds::Qos kFeedbackQos{true, false, 10};
inline constexpr dds::Qos kStatusQos{true, true, 1};

/// One of the action's services: its name under ACTION/_action/ and its request and reply types.
template <typename RequestT, typename ReplyT>
struct Service {
  using Request = RequestT;
  using Reply = ReplyT;
  const char* name;
  const char* request_ros_type;  ///< as a robot's report names it: "nav2_msgs/action/NavigateToPose_SendGoal_Request"
  const dds_topic_descriptor_t& request_type;
  const dds_topic_descriptor_t& reply_type;
};
using SendGoal = Service<msg::NavigateToPoseSendGoalRequest, msg::NavigateToPoseSendGoalResponse>;
using GetResult = Service<msg::NavigateToPoseGetResultRequest, msg::NavigateToPoseGetResultResponse>;
using CancelGoal = Service<msg::CancelGoalRequest, msg::CancelGoalResponse>;
inline const SendGoal kSendGoal{"send_goal", "nav2_msgs/action/NavigateToPose_SendGoal_Request",
                                nav2_msgs_action_dds__NavigateToPose_SendGoal_Request__desc,
                                nav2_msgs_action_dds__NavigateToPose_SendGoal_Response__desc};
inline const GetResult kGetResult{"get_result", "nav2_msgs/action/NavigateToPose_GetResult_Request",
                                  nav2_msgs_action_dds__NavigateToPose_GetResult_Request__desc,
                                  nav2_msgs_action_dds__NavigateToPose_GetResult_Response__desc};
inline const CancelGoal kCancelGoal{"cancel_goal", "action_msgs/srv/CancelGoal_Request", action_msgs_srv_dds__CancelGoal_Request__desc,
                                    action_msgs_srv_dds__CancelGoal_Response__desc};

/// The DDS topic of the action's topic `what` ("feedback", "status"), and the ROS 2 name of one of its
/// services ("/navigate_to_pose/_action/send_goal"), for action `name` in `ros_namespace`.
inline std::string action_topic(const std::string& ros_namespace, const std::string& name, const char* what) {
  return dds::topic_name(ros_namespace, name + "/_action/" + what);
}
inline std::string service_ros_name(const std::string& ros_namespace, const std::string& name, const char* service) {
  return action_topic(ros_namespace, name, service).substr(2);
}

/// The request header's client id: the request writer's instance handle, as rmw_cyclonedds_cpp takes it.
inline std::uint64_t client_guid(dds_entity_t request_writer) {
  dds_instance_handle_t handle = 0;
  dds::checked(dds_get_instance_handle(request_writer, &handle), "dds_get_instance_handle");
  return handle;
}

/// A service's two endpoints with the one id rmw_cyclonedds_cpp gives both ("clientid=...;" or
/// "serviceid=...;"): a client (`kClient`) writes requests and reads replies, a server the other way round.
template <typename S, bool kClient>
struct ServiceEndpoints {
  template <typename T>
  using Out = dds::Writer<T>;
  template <typename T>
  using In = dds::Reader<T>;
  using RequestEnd = std::conditional_t<kClient, Out<typename S::Request>, In<typename S::Request>>;
  using ReplyEnd = std::conditional_t<kClient, In<typename S::Reply>, Out<typename S::Reply>>;

  ServiceEndpoints(dds::Participant& p, const std::string& ros_namespace, const std::string& action, const S& service)
      : ros_name(service_ros_name(ros_namespace, action, service.name)),
        ros_type(service.request_ros_type),
        id(p.next_service_id(kClient ? "clientid" : "serviceid")),
        request(p, service.request_type, dds::request_topic_name(ros_namespace, action + "/_action/" + service.name), kServiceQos, id),
        reply(p, service.reply_type, dds::reply_topic_name(ros_namespace, action + "/_action/" + service.name), kServiceQos, id),
        guid(kClient ? client_guid(request.id()) : 0) {}
  const std::string ros_name;  ///< "/navigate_to_pose/_action/send_goal"
  const char* const ros_type;  ///< the request's
  const std::string id;
  RequestEnd request;
  ReplyEnd reply;
  const std::uint64_t guid;  ///< a client's: the request header's id, which the server's replies carry back
};
template <typename S>
using ServiceClient = ServiceEndpoints<S, true>;
template <typename S>
using ServiceServer = ServiceEndpoints<S, false>;

using GoalId = std::array<std::uint8_t, 16>;
inline GoalId id_of(const msg::UUID& u) {
  GoalId id;
  std::memcpy(id.data(), u.uuid, id.size());
  return id;
}
inline msg::UUID uuid_of(const GoalId& id) {
  msg::UUID u;
  std::memcpy(u.uuid, id.data(), id.size());
  return u;
}
/// A random (version 4) UUID, as rclcpp_action makes a goal's id.
inline GoalId random_goal_id(std::mt19937_64& rng) {
  GoalId id;
  for (std::size_t i = 0; i < id.size(); i += 8) {
    const std::uint64_t r = rng();
    std::memcpy(id.data() + i, &r, 8);
  }
  id[6] = std::uint8_t((id[6] & 0x0f) | 0x40);
  id[8] = std::uint8_t((id[8] & 0x3f) | 0x80);
  return id;
}
inline bool is_zero(const GoalId& id) {
  for (std::uint8_t b : id)
    if (b != 0) return false;
  return true;
}
/// The first 8 hex digits of a goal's id, for logs.
inline std::string short_id(const GoalId& id) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s;
  for (int i = 0; i < 4; ++i) (s += kHex[id[std::size_t(i)] >> 4]) += kHex[id[std::size_t(i)] & 15];
  return s;
}

}  // namespace vemx::ros2::action
