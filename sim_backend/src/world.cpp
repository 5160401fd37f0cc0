#include "vemx/sim_backend/world.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "geometry.hpp"
#include "shipped_worlds.hpp"
#include "vemx/common/nearest.hpp"

namespace vemx::sim {

namespace {

constexpr double kClosureTolerance_m = 1e-6;
constexpr double kOnBoundaryTolerance_m = 0.01;

struct AnomalyName {
  AnomalyKind kind;
  std::string_view name;
};
constexpr AnomalyName kAnomalyNames[] = {
    {AnomalyKind::none, "none"},
    {AnomalyKind::vegetation, "vegetation"},
    {AnomalyKind::static_objects, "static_objects"},
    {AnomalyKind::dynamic_people, "dynamic_people"},
    {AnomalyKind::dynamic_objects, "dynamic_objects"},
    {AnomalyKind::multi_dynamic, "multi_dynamic"},
    {AnomalyKind::noisy_tv, "noisy_tv"},
};

struct TextureName {
  TextureKind kind;
  std::string_view name;
};
constexpr TextureName kTextureNames[] = {
    {TextureKind::plain, "plain"},     {TextureKind::leaves, "leaves"}, {TextureKind::bark, "bark"},   {TextureKind::checker, "checker"},
    {TextureKind::stripes, "stripes"}, {TextureKind::dots, "dots"},     {TextureKind::noise, "noise"},
};

template <typename Table>
std::string names_of(const Table& table) {
  std::string out;
  for (const auto& entry : table) {
    if (!out.empty()) out += ", ";
    out += entry.name;
  }
  return out;
}

/// Reads one world file, turning every problem into a WorldError at the line it concerns.
class Parser {
 public:
  explicit Parser(std::string source) : source_(std::move(source)) {}

  World parse(const std::string& text) {
    YAML::Node root;
    try {
      root = YAML::Load(text);
    } catch (const YAML::ParserException& e) {
      throw WorldError(source_, e.mark.line + 1, "not valid YAML: " + e.msg);
    }
    if (!root.IsMap()) fail(root, "the world file must be a mapping with name, surfaces, walls, rooms and spawn");

    World world;
    world.source = source_;
    world.name = scalar<std::string>(root, "name");
    read_surfaces(root, world);
    world.floor_surface = surface_ref(root, "floor_surface", world);
    if (root["sky"]) world.sky_color = color(root["sky"], "sky");

    const YAML::Node defaults = root["wall_defaults"];
    const double default_height = defaults ? positive(defaults, "height_m") : 1.5;
    const double default_thickness = defaults ? positive(defaults, "thickness_m") : 0.1;
    const int default_wall_surface = defaults && defaults["surface"] ? surface_ref(defaults, "surface", world) : world.surface_index("wall");

    for (const YAML::Node& w : sequence(root, "walls")) {
      Wall wall;
      wall.line = line_of(w);
      wall.from = point(required(w, "from"), "from");
      wall.to = point(required(w, "to"), "to");
      wall.height_m = w["height_m"] ? positive(w, "height_m") : default_height;
      wall.thickness_m = w["thickness_m"] ? positive(w, "thickness_m") : default_thickness;
      wall.surface = w["surface"] ? surface_ref(w, "surface", world) : default_wall_surface;
      if (wall.surface < 0) fail(w, "field 'surface': no wall surface given and no surface named 'wall' exists");
      if (distance(wall.from, wall.to) < 1e-6) fail(w, "wall has zero length: 'from' equals 'to'");
      world.walls.push_back(wall);
    }
    if (world.walls.empty()) fail(root["walls"], "field 'walls': a world needs at least one wall");
    world.bounds = wall_bounds(world.walls);

    read_rooms(root, world);
    if (root["objects"]) {
      for (const YAML::Node& o : sequence(root, "objects")) world.objects.push_back(read_object(o, world));
    }
    if (root["actors"]) {
      for (const YAML::Node& a : sequence(root, "actors")) world.actors.push_back(read_actor(a, world));
    }
    read_spawn(root, world);
    return world;
  }

 private:
  [[noreturn]] void fail(const YAML::Node& near, const std::string& reason) const { throw WorldError(source_, line_of(near), reason); }
  [[noreturn]] void fail_at(int line, const std::string& reason) const { throw WorldError(source_, line, reason); }

  static int line_of(const YAML::Node& node) {
    const int line = node.Mark().line;
    return line >= 0 ? line + 1 : 0;
  }

  YAML::Node required(const YAML::Node& parent, const std::string& key) const {
    if (!parent.IsMap()) fail(parent, "expected a mapping holding field '" + key + "'");
    YAML::Node child = parent[key];
    if (!child) fail(parent, "missing field '" + key + "'");
    return child;
  }

  template <typename T>
  T as(const YAML::Node& node, const std::string& field, const char* expected) const {
    try {
      if (!node.IsScalar()) fail(node, "field '" + field + "': expected " + expected);
      return node.as<T>();
    } catch (const YAML::BadConversion&) {
      fail(node, "field '" + field + "': expected " + expected + ", got '" + node.Scalar() + "'");
    }
  }

  template <typename T>
  T scalar(const YAML::Node& parent, const std::string& key) const {
    if constexpr (std::is_same_v<T, std::string>) {
      return as<std::string>(required(parent, key), key, "a string");
    } else if constexpr (std::is_same_v<T, bool>) {
      return as<bool>(required(parent, key), key, "true or false");
    } else {
      const T value = as<T>(required(parent, key), key, "a number");
      if constexpr (std::is_floating_point_v<T>) {
        if (!std::isfinite(value)) fail(parent[key], "field '" + key + "': must be finite");
      }
      return value;
    }
  }

  double positive(const YAML::Node& parent, const std::string& key) const {
    const double v = scalar<double>(parent, key);
    if (!(v > 0.0)) fail(parent[key], "field '" + key + "': must be positive, got " + parent[key].Scalar());
    return v;
  }
  double non_negative(const YAML::Node& parent, const std::string& key, double fallback) const {
    if (!parent[key]) return fallback;
    const double v = scalar<double>(parent, key);
    if (v < 0.0) fail(parent[key], "field '" + key + "': must not be negative, got " + parent[key].Scalar());
    return v;
  }
  double optional_number(const YAML::Node& parent, const std::string& key, double fallback) const {
    return parent[key] ? scalar<double>(parent, key) : fallback;
  }

  std::vector<YAML::Node> sequence(const YAML::Node& parent, const std::string& key) const {
    const YAML::Node node = required(parent, key);
    if (!node.IsSequence()) fail(node, "field '" + key + "': expected a list");
    return {node.begin(), node.end()};
  }

  Vec2 point(const YAML::Node& node, const std::string& field) const {
    if (!node.IsSequence() || node.size() != 2) fail(node, "field '" + field + "': expected a point [x, y]");
    const Vec2 p{as<double>(node[0], field, "a number"), as<double>(node[1], field, "a number")};
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) fail(node, "field '" + field + "': must be finite");
    return p;
  }

  std::vector<Vec2> points(const YAML::Node& node, const std::string& field) const {
    if (!node.IsSequence() || node.size() == 0) fail(node, "field '" + field + "': expected a list of points [x, y]");
    std::vector<Vec2> out;
    for (const YAML::Node& p : node) out.push_back(point(p, field));
    return out;
  }

  /// A closed ring: at least three distinct vertices and the last equal to the first.
  std::vector<Vec2> closed_polygon(const YAML::Node& parent, const std::string& key) const {
    const YAML::Node node = required(parent, key);
    std::vector<Vec2> ring = points(node, key);
    if (ring.size() < 4) fail(node, "field '" + key + "': a closed polygon needs at least 3 vertices and the first repeated last");
    const Vec2 first = ring.front(), last = ring.back();
    if (distance(first, last) > kClosureTolerance_m) {
      std::ostringstream msg;
      msg << "field '" << key << "': polygon does not close: last vertex (" << last.x << ", " << last.y << ") differs from first (" << first.x << ", "
          << first.y << ")";
      fail(node, msg.str());
    }
    ring.pop_back();
    if (std::abs(polygon_area(ring)) < 1e-9) fail(node, "field '" + key + "': polygon has zero area");
    return ring;
  }

  std::array<float, 3> color(const YAML::Node& node, const std::string& field) const {
    if (!node.IsSequence() || node.size() != 3) fail(node, "field '" + field + "': expected [r, g, b] in [0, 1]");
    std::array<float, 3> c{};
    for (std::size_t i = 0; i < 3; ++i) {
      const double v = as<double>(node[i], field, "a number");
      if (!(v >= 0.0 && v <= 1.0)) fail(node, "field '" + field + "': colour components must be in [0, 1]");
      c[i] = float(v);
    }
    return c;
  }

  void read_surfaces(const YAML::Node& root, World& world) const {
    for (const YAML::Node& s : sequence(root, "surfaces")) {
      Surface surface;
      surface.name = scalar<std::string>(s, "name");
      if (world.surface_index(surface.name) >= 0) fail(s, "surface '" + surface.name + "' is defined twice");
      if (s["shade"]) {
        const double shade = scalar<double>(s, "shade");
        if (!(shade >= 0.0 && shade <= 1.0)) fail(s["shade"], "field 'shade': must be in [0, 1]");
        surface.color = {float(shade), float(shade), float(shade)};
      } else {
        surface.color = color(required(s, "color"), "color");
      }
      if (s["texture"]) {
        const std::string name = scalar<std::string>(s, "texture");
        const auto* it = std::find_if(std::begin(kTextureNames), std::end(kTextureNames), [&](const TextureName& t) { return t.name == name; });
        if (it == std::end(kTextureNames))
          fail(s["texture"], "field 'texture': unknown texture '" + name + "' (known: " + names_of(kTextureNames) + ")");
        surface.texture = it->kind;
      }
      if (s["texture_scale_m"]) surface.texture_scale_m = positive(s, "texture_scale_m");
      world.surfaces.push_back(surface);
    }
  }

  int surface_ref(const YAML::Node& parent, const std::string& key, const World& world) const {
    const std::string name = scalar<std::string>(parent, key);
    const int index = world.surface_index(name);
    if (index < 0) fail(parent[key], "field '" + key + "': unknown surface '" + name + "'");
    return index;
  }
  int surface_or(const YAML::Node& parent, const std::string& key, const World& world, const char* fallback) const {
    if (parent[key]) return surface_ref(parent, key, world);
    const int index = world.surface_index(fallback);
    if (index < 0) fail(parent, std::string("field '") + key + "': not given and no default surface '" + fallback + "' exists");
    return index;
  }

  void read_rooms(const YAML::Node& root, World& world) const {
    std::set<std::string> ids;
    for (const YAML::Node& r : sequence(root, "rooms")) {
      Room room;
      room.line = line_of(r);
      room.id = scalar<std::string>(r, "id");
      if (!ids.insert(room.id).second) fail(r, "room id '" + room.id + "' is used twice");
      const std::string kind = scalar<std::string>(r, "kind");
      const auto parsed = anomaly_kind_from_string(kind);
      if (!parsed) fail(r["kind"], "field 'kind': unknown anomaly kind '" + kind + "' (known: " + names_of(kAnomalyNames) + ")");
      room.kind = *parsed;
      room.polygon = closed_polygon(r, "polygon");
      const YAML::Node door = required(r, "doorway");
      const std::vector<Vec2> ends = points(door, "doorway");
      if (ends.size() != 2) fail(door, "field 'doorway': expected two points [[x, y], [x, y]]");
      room.doorway_from = ends[0];
      room.doorway_to = ends[1];
      for (const Vec2& end : ends) {
        if (distance_to_ring(end, room.polygon) > kOnBoundaryTolerance_m) fail(door, "field 'doorway': its ends must lie on the room's polygon");
      }
      for (const Wall& wall : world.walls) {
        // Shrink the doorway a little at both ends: the walls beside it touch its ends by design.
        const Vec2 dir = normalized(sub(room.doorway_to, room.doorway_from));
        const double shrink = wall.thickness_m / 2.0 + kOnBoundaryTolerance_m;
        const Vec2 a = add(room.doorway_from, scale(dir, shrink)), b = sub(room.doorway_to, scale(dir, shrink));
        if (segment_hits_wall(a, b, wall, 0.0)) fail(door, "field 'doorway': blocked by the wall at line " + std::to_string(wall.line));
      }
      world.rooms.push_back(room);
    }
  }

  StaticObject read_object(const YAML::Node& o, const World& world) const {
    StaticObject object;
    object.line = line_of(o);
    object.kind = scalar<std::string>(o, "kind");
    const Vec2 center = point(required(o, "center"), "center");
    const double yaw = optional_number(o, "yaw_rad", 0.0);
    const double elevation = non_negative(o, "elevation_m", 0.0);
    if (object.kind == "box") {
      object.parts.push_back(Part{ShapeKind::box, center, yaw, elevation, size3(o), surface_ref(o, "surface", world)});
    } else if (object.kind == "cylinder") {
      const double d = positive(o, "diameter_m"), h = positive(o, "height_m");
      object.parts.push_back(Part{ShapeKind::cylinder, center, yaw, elevation, {d, d, h}, surface_ref(o, "surface", world)});
    } else if (object.kind == "tree") {
      // A trunk and a crown: the crown is what makes vegetation look unlike a plain wall.
      const double h = positive(o, "height_m");
      const double crown = o["crown_m"] ? positive(o, "crown_m") : 0.6;
      const double trunk = 0.12;
      object.parts.push_back(Part{ShapeKind::cylinder, center, yaw, 0.0, {trunk, trunk, h * 0.45}, surface_or(o, "trunk_surface", world, "bark")});
      object.parts.push_back(
          Part{ShapeKind::box, center, yaw + 0.4, h * 0.4, {crown, crown, h * 0.6}, surface_or(o, "crown_surface", world, "leaves")});
    } else if (object.kind == "bush") {
      const double s = positive(o, "size_m");
      object.parts.push_back(Part{ShapeKind::box, center, yaw, 0.0, {s, s, s * 0.8}, surface_or(o, "surface", world, "leaves")});
    } else if (object.kind == "screen") {
      // A thin panel with a dark frame around its picture; the picture is usually the noisy TV.
      const double w = positive(o, "width_m"), h = positive(o, "height_m");
      object.parts.push_back(
          Part{ShapeKind::box, center, yaw, elevation, {0.06, w + 0.1, h + 0.1}, surface_or(o, "frame_surface", world, "screen_frame")});
      const Vec2 front{center.x + 0.035 * std::cos(yaw), center.y + 0.035 * std::sin(yaw)};
      object.parts.push_back(Part{ShapeKind::box, front, yaw, elevation + 0.05, {0.01, w, h}, surface_ref(o, "surface", world)});
    } else {
      fail(o["kind"], "field 'kind': unknown object kind '" + object.kind + "' (known: box, cylinder, tree, bush, screen)");
    }
    return object;
  }

  std::array<double, 3> size3(const YAML::Node& parent) const {
    const YAML::Node node = required(parent, "size_m");
    if (!node.IsSequence() || node.size() != 3) fail(node, "field 'size_m': expected [x, y, z] in metres");
    std::array<double, 3> s{};
    for (std::size_t i = 0; i < 3; ++i) {
      s[i] = as<double>(node[i], "size_m", "a number");
      if (!(s[i] > 0.0)) fail(node, "field 'size_m': extents must be positive");
    }
    return s;
  }

  Actor read_actor(const YAML::Node& a, const World& world) const {
    Actor actor;
    actor.line = line_of(a);
    actor.name = scalar<std::string>(a, "name");
    actor.kind = scalar<std::string>(a, "kind");
    actor.path = points(required(a, "path"), "path");
    actor.loop = a["loop"] ? scalar<bool>(a, "loop") : true;
    actor.speed_mps = a["speed_mps"] ? positive(a, "speed_mps") : 0.5;
    actor.pause_s = non_negative(a, "pause_s", 0.0);
    actor.spin_radps = optional_number(a, "spin_radps", 0.0);
    if (actor.kind == "person") {
      // Legs, torso and head; the torso carries the clothes, so people differ by their surface.
      const int clothes = surface_ref(a, "surface", world);
      const int skin = surface_or(a, "skin_surface", world, "skin");
      actor.parts.push_back(Part{ShapeKind::box, {0, 0}, 0, 0.0, {0.2, 0.32, 0.75}, surface_or(a, "legs_surface", world, "trousers")});
      actor.parts.push_back(Part{ShapeKind::box, {0, 0}, 0, 0.75, {0.24, 0.42, 0.58}, clothes});
      actor.parts.push_back(Part{ShapeKind::box, {0.01, 0}, 0, 1.36, {0.2, 0.18, 0.22}, skin});
      actor.footprint_radius_m = 0.25;
      actor.gait_bob = true;
    } else if (actor.kind == "box") {
      const auto s = size3(a);
      actor.parts.push_back(Part{ShapeKind::box, {0, 0}, 0, non_negative(a, "elevation_m", 0.0), s, surface_ref(a, "surface", world)});
      actor.footprint_radius_m = 0.5 * std::hypot(s[0], s[1]);
    } else if (actor.kind == "cylinder") {
      const double d = positive(a, "diameter_m"), h = positive(a, "height_m");
      actor.parts.push_back(Part{ShapeKind::cylinder, {0, 0}, 0, 0.0, {d, d, h}, surface_ref(a, "surface", world)});
      actor.footprint_radius_m = d / 2.0;
    } else {
      fail(a["kind"], "field 'kind': unknown actor kind '" + actor.kind + "' (known: person, box, cylinder)");
    }
    actor.face_travel = a["face_travel"] ? scalar<bool>(a, "face_travel") : actor.kind == "person";

    const YAML::Node path_node = a["path"];
    const std::size_t n = actor.path.size();
    const std::size_t segments = n < 2 ? 0 : (actor.loop ? n : n - 1);
    for (std::size_t i = 0; i < segments; ++i) {
      const Vec2 p = actor.path[i], q = actor.path[(i + 1) % n];
      for (const Wall& wall : world.walls) {
        if (segment_hits_wall(p, q, wall, actor.footprint_radius_m)) {
          std::ostringstream msg;
          msg << "field 'path': actor '" << actor.name << "' would walk through the wall at line " << wall.line << " between (" << p.x << ", " << p.y
              << ") and (" << q.x << ", " << q.y << ")";
          fail(path_node[i], msg.str());
        }
      }
    }
    if (n == 1) {
      for (const Wall& wall : world.walls) {
        if (segment_hits_wall(actor.path[0], actor.path[0], wall, actor.footprint_radius_m))
          fail(path_node[0], "field 'path': actor '" + actor.name + "' stands inside the wall at line " + std::to_string(wall.line));
      }
    }
    return actor;
  }

  void read_spawn(const YAML::Node& root, World& world) const {
    world.spawn_polygon = closed_polygon(root, "spawn");
    const Bounds& b = world.bounds;
    for (const Vec2& v : world.spawn_polygon) {
      if (v.x < b.min.x || v.x > b.max.x || v.y < b.min.y || v.y > b.max.y) {
        std::ostringstream msg;
        msg << "field 'spawn': vertex (" << v.x << ", " << v.y << ") lies outside the map, whose walls span [" << b.min.x << ", " << b.max.x
            << "] x [" << b.min.y << ", " << b.max.y << "]";
        fail(root["spawn"], msg.str());
      }
    }
  }

  static Bounds wall_bounds(const std::vector<Wall>& walls) {
    Bounds b{{1e300, 1e300}, {-1e300, -1e300}};
    for (const Wall& w : walls) {
      for (const Vec2& p : {w.from, w.to}) {
        b.min.x = std::min(b.min.x, p.x - w.thickness_m / 2);
        b.min.y = std::min(b.min.y, p.y - w.thickness_m / 2);
        b.max.x = std::max(b.max.x, p.x + w.thickness_m / 2);
        b.max.y = std::max(b.max.y, p.y + w.thickness_m / 2);
      }
    }
    return b;
  }

  std::string source_;
};

}  // namespace

std::string_view to_string(AnomalyKind kind) {
  for (const auto& entry : kAnomalyNames)
    if (entry.kind == kind) return entry.name;
  return "none";
}

std::optional<AnomalyKind> anomaly_kind_from_string(std::string_view name) {
  for (const auto& entry : kAnomalyNames)
    if (entry.name == name) return entry.kind;
  return std::nullopt;
}

std::string_view to_string(TextureKind kind) {
  for (const auto& entry : kTextureNames)
    if (entry.kind == kind) return entry.name;
  return "plain";
}

bool Room::contains(Vec2 p) const { return point_in_polygon(p, polygon); }

const Room* World::room_at(Vec2 p) const {
  for (const Room& room : rooms)
    if (room.contains(p)) return &room;
  return nullptr;
}

int World::surface_index(std::string_view surface_name) const {
  for (std::size_t i = 0; i < surfaces.size(); ++i)
    if (surfaces[i].name == surface_name) return int(i);
  return -1;
}

WorldError::WorldError(std::string file, int line, std::string reason)
    : std::runtime_error(line > 0 ? file + ":" + std::to_string(line) + ": " + reason : file + ": " + reason),
      file_(std::move(file)),
      line_(line),
      reason_(std::move(reason)) {}

World parse_world(const std::string& yaml_text, const std::string& source) { return Parser(source).parse(yaml_text); }

World load_world_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw WorldError(path, 0, "cannot open the world file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_world(text.str(), path);
}

World load_world(const std::string& name_or_path) {
  for (const ShippedWorld& shipped : shipped_worlds()) {
    if (shipped.name == name_or_path) return parse_world(std::string(shipped.yaml), "<shipped>/" + std::string(shipped.name) + ".yaml");
  }
  std::ifstream probe(name_or_path);
  if (!probe) {
    // The names from the embedded list, so that a world added to sim_backend/worlds/ is offered too.
    const std::vector<std::string> names = shipped_world_names();
    std::string known, suggestion;
    for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
    if (const std::vector<std::string> near = nearest_names(name_or_path, names, 1); !near.empty()) suggestion = "; did you mean " + near[0] + "?";
    throw WorldError(name_or_path, 0, "no shipped world of that name and no such file" + suggestion + " (shipped: " + known + ")");
  }
  return load_world_file(name_or_path);
}

std::vector<std::string> shipped_world_names() {
  std::vector<std::string> names;
  for (const ShippedWorld& shipped : shipped_worlds()) names.emplace_back(shipped.name);
  return names;
}

}  // namespace vemx::sim
