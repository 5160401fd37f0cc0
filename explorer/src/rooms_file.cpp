#include "vemx/explorer/rooms_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>

#include "vemx/common/errors.hpp"

namespace vemx::explorer {

std::vector<RoomInfo> parse_rooms_file(const std::string& yaml_text) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw InvalidArgument("rooms", std::string("not YAML: ") + e.what());
  }
  if (!root.IsMap() || !root["rooms"] || !root["rooms"].IsSequence()) throw InvalidArgument("rooms", "expected a map with a 'rooms' list");
  const YAML::Node list = root["rooms"];
  if (list.size() > kMaxRooms) throw InvalidArgument("rooms", std::to_string(list.size()) + " rooms, more than " + std::to_string(kMaxRooms));
  std::vector<RoomInfo> rooms;
  std::set<std::string> ids;
  std::size_t vertices = 0;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const YAML::Node r = list[i];
    const std::string where = "room " + std::to_string(i + 1);
    auto refuse = [&](const std::string& what) { throw InvalidArgument("rooms", where + ": " + what); };
    if (!r.IsMap()) refuse("expected a map with id and polygon");
    try {
      RoomInfo room;
      room.id = r["id"] ? r["id"].as<std::string>() : "";
      if (room.id.empty()) refuse("id: missing or empty");
      if (!ids.insert(room.id).second) refuse("id: '" + room.id + "' appears twice");
      room.kind = r["kind"] ? r["kind"].as<std::string>() : "none";
      room.anomalous = r["anomalous"] ? r["anomalous"].as<bool>() : room.kind != "none";
      const YAML::Node polygon = r["polygon"];
      if (!polygon || !polygon.IsSequence() || polygon.size() < 3) refuse("polygon: needs a list of at least 3 [x, y] vertices");
      vertices += polygon.size();
      if (vertices > kMaxRoomVertices) throw InvalidArgument("rooms", "more than " + std::to_string(kMaxRoomVertices) + " vertices in all");
      for (const YAML::Node& v : polygon) {
        if (!v.IsSequence() || v.size() != 2) refuse("polygon: each vertex is [x, y]");
        const planner::Point2 p{v[0].as<double>(), v[1].as<double>()};
        if (!std::isfinite(p.x) || !std::isfinite(p.y)) refuse("polygon: a vertex is not finite");
        room.polygon.push_back(p);
      }
      rooms.push_back(std::move(room));
    } catch (const YAML::Exception& e) {
      refuse(std::string("a value of the wrong type (") + e.what() + ")");
    }
  }
  return rooms;
}

std::string rooms_file(const std::vector<RoomInfo>& rooms, const std::string& frame) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap << YAML::Key << "frame" << YAML::Value << frame << YAML::Key << "rooms" << YAML::Value << YAML::BeginSeq;
  for (const RoomInfo& r : rooms) {
    out << YAML::BeginMap << YAML::Key << "id" << YAML::Value << r.id << YAML::Key << "kind" << YAML::Value << r.kind << YAML::Key << "anomalous"
        << YAML::Value << r.anomalous << YAML::Key << "polygon" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const planner::Point2& p : r.polygon) out << YAML::Flow << YAML::BeginSeq << p.x << p.y << YAML::EndSeq;
    out << YAML::EndSeq << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace vemx::explorer
