#pragma once
// A simulated world as loaded from a world file (YAML): walls, rooms with their anomaly kind, static
// objects, scripted actors, the spawn region and the surfaces things are painted with. Loading validates
// everything and refuses a bad file with WorldError naming the file, the line and the reason.

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "vemx/robot/types.hpp"

namespace vemx::sim {

using Vec2 = robot::Point2;
using robot::point_in_polygon;

/// The visual anomaly a room holds; `none` is a plain, featureless room.
enum class AnomalyKind { none, vegetation, static_objects, dynamic_people, dynamic_objects, multi_dynamic, noisy_tv };

std::string_view to_string(AnomalyKind kind);
std::optional<AnomalyKind> anomaly_kind_from_string(std::string_view name);

/// Procedural textures; `noise` is re-drawn every frame (the noisy TV).
enum class TextureKind { plain, leaves, bark, checker, stripes, dots, noise };
std::string_view to_string(TextureKind kind);

struct Surface {
  std::string name;
  std::array<float, 3> color{0.7f, 0.7f, 0.7f};  ///< linear RGB albedo in [0,1]; `shade: s` sets all three
  TextureKind texture = TextureKind::plain;
  double texture_scale_m = 0.5;  ///< metres covered by one repeat of the texture
};

/// A wall segment of the given thickness, centred on the segment, standing on the floor.
struct Wall {
  Vec2 from, to;
  double height_m = 0.0;
  double thickness_m = 0.0;
  int surface = 0;  ///< index into World::surfaces
  int line = 0;     ///< 1-based line in the world file, for messages
};

enum class ShapeKind { box, cylinder };

/// One solid piece: a box (size = x, y, z extents) or a vertical cylinder (size = diameter, diameter, height),
/// its base at `elevation_m` above the floor, in the frame of whatever owns it.
struct Part {
  ShapeKind shape = ShapeKind::box;
  Vec2 center;
  double yaw_rad = 0.0;
  double elevation_m = 0.0;
  std::array<double, 3> size_m{0.0, 0.0, 0.0};
  int surface = 0;
};

/// A static object: one or more parts in the world frame (a tree is a trunk and a crown).
struct StaticObject {
  std::string kind;  ///< box, cylinder, tree, bush, screen
  std::vector<Part> parts;
  int line = 0;
};

/// A kinematic actor following a waypoint path; parts are in the actor frame (x forward).
struct Actor {
  std::string name;
  std::string kind;  ///< person, box, cylinder
  std::vector<Part> parts;
  double footprint_radius_m = 0.0;  ///< covers every part; used to check the path against walls
  std::vector<Vec2> path;           ///< waypoints in the world frame; one waypoint = stays in place
  bool loop = true;                 ///< true: back to the first waypoint; false: back and forth
  double speed_mps = 0.5;
  double pause_s = 0.0;     ///< wait at each waypoint
  double spin_radps = 0.0;  ///< turning in place on top of the heading of travel
  bool gait_bob = false;    ///< people bob up and down as they walk
  bool face_travel = true;  ///< yaw follows the direction of travel
  int line = 0;
};

struct Room {
  std::string id;
  AnomalyKind kind = AnomalyKind::none;
  std::vector<Vec2> polygon;  ///< closed ring in the file; stored without the repeated last vertex
  Vec2 doorway_from, doorway_to;
  int line = 0;

  bool anomalous() const { return kind != AnomalyKind::none; }
  bool contains(Vec2 p) const;
};

struct Bounds {
  Vec2 min, max;
};

struct World {
  std::string name;
  std::string source;  ///< the file path, or "<shipped>/NAME"
  std::vector<Surface> surfaces;
  int floor_surface = 0;
  std::array<float, 3> sky_color{0.55f, 0.6f, 0.65f};
  std::vector<Wall> walls;
  std::vector<Room> rooms;
  std::vector<StaticObject> objects;
  std::vector<Actor> actors;
  std::vector<Vec2> spawn_polygon;  ///< start poses are drawn from inside it
  Bounds bounds;                    ///< the walls' bounding box

  /// The room whose polygon holds `p`, or nullptr in the hall and corridors.
  const Room* room_at(Vec2 p) const;
  int surface_index(std::string_view name) const;  ///< -1 when absent
};

/// A refused world file: `what()` reads "FILE:LINE: REASON", or "FILE: REASON" where no line applies (line 0:
/// a file that cannot be opened, a name that is neither a shipped world nor a file).
class WorldError : public std::runtime_error {
 public:
  WorldError(std::string file, int line, std::string reason);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string file_;
  int line_;
  std::string reason_;
};

/// Parses and validates world YAML. `source` names it in error messages.
World parse_world(const std::string& yaml_text, const std::string& source);
World load_world_file(const std::string& path);
/// A shipped world's name (shipped_world_names(): eight_rooms, eight_rooms_empty, noisy_tv, ...) or the path of a
/// world file.
World load_world(const std::string& name_or_path);
std::vector<std::string> shipped_world_names();

}  // namespace vemx::sim
