#include "vemx/ros2_backend/bag.hpp"

#include <map>
#include <optional>

#include "cdr_stream.hpp"
#include "messages.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/mcap/mcap.hpp"

namespace vemx::ros2 {

namespace {

constexpr const char* kImageType = "sensor_msgs/msg/Image";
constexpr const char* kCompressedType = "sensor_msgs/msg/CompressedImage";

bool is_camera_type(const std::string& type) { return type == kImageType || type == kCompressedType; }

/// "/a (pkg/msg/T), /b (pkg/msg/U)": a bag's topics for a message.
std::string topics_text(const mcap::Reader& reader) {
  std::string out;
  for (const auto& [id, channel] : reader.channels()) {
    const auto schema = reader.schemas().find(channel.schema_id);
    out += (out.empty() ? "" : ", ") + channel.topic + " (" + (schema == reader.schemas().end() ? "no schema" : schema->second.name) + ")";
  }
  return out.empty() ? "none" : out;
}

}  // namespace

BagFrames read_camera_frames(const std::string& path, const std::string& topic, int width, int height, int channels) {
  std::optional<mcap::Reader> reader;
  try {
    reader.emplace(path, mcap::ReadOptions{true});
  } catch (const mcap::McapError& e) {
    throw InvalidArgument("mcap", e.what());
  }
  auto schema_of = [&](const mcap::Channel& c) -> std::string {
    const auto it = reader->schemas().find(c.schema_id);
    return it == reader->schemas().end() ? "" : it->second.name;
  };
  // The channel to read: the one named, or the only camera topic.
  const mcap::Channel* chosen = nullptr;
  std::vector<const mcap::Channel*> cameras;
  for (const auto& [id, channel] : reader->channels()) {
    if (is_camera_type(schema_of(channel))) cameras.push_back(&channel);
    if (!topic.empty() && channel.topic == topic) chosen = &channel;
  }
  if (topic.empty()) {
    if (cameras.empty())
      throw InvalidArgument("mcap",
                            path + " has no camera topic (" + kImageType + " or " + kCompressedType + "); its topics: " + topics_text(*reader));
    if (cameras.size() > 1) {
      std::string names;
      for (const mcap::Channel* c : cameras) names += (names.empty() ? "" : ", ") + c->topic;
      throw InvalidArgument("topic", path + " has several camera topics (" + names + "): name one");
    }
    chosen = cameras.front();
  }
  if (!chosen) throw InvalidArgument("topic", "'" + topic + "' is not a topic of " + path + "; its topics: " + topics_text(*reader));
  BagFrames out;
  out.topic = chosen->topic;
  out.type = schema_of(*chosen);
  out.truncation = reader->truncation();
  if (!is_camera_type(out.type))
    throw InvalidArgument("topic", out.topic + " has schema '" + out.type + "', not " + kImageType + " or " + kCompressedType);
  if (chosen->message_encoding != "cdr")
    throw InvalidArgument("topic", out.topic + " has message encoding '" + chosen->message_encoding + "', not cdr (ROS 2)");
  const std::uint16_t channel_id = chosen->id;
  const bool compressed = out.type == kCompressedType;
  try {
    reader->for_each_message([&](const mcap::Message& m) {
      if (m.channel_id != channel_id) return;
      const double t_s = double(m.log_time_ns) * 1e-9;
      try {
        if (compressed) {
          const cdr::Decoded<msg::CompressedImage> image(sensor_msgs_msg_dds__CompressedImage__desc, m.data);
          if (std::optional<robot::Image> frame = to_image(*image, width, height, channels, t_s)) return out.frames.push_back(std::move(*frame));
        } else {
          const cdr::Decoded<msg::Image> image(sensor_msgs_msg_dds__Image__desc, m.data);
          if (!check_image(*image)) return out.frames.push_back(to_image(*image, width, height, channels, t_s));
        }
      } catch (const cdr::CdrError&) {  // counted below, as an unusable image is
      }
      ++out.skipped;
    });
  } catch (const mcap::McapError& e) {
    throw InvalidArgument("mcap", e.what());
  }
  return out;
}

}  // namespace vemx::ros2
