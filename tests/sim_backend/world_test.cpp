#include "vemx/sim_backend/world.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include "../support/test_worlds.hpp"

using namespace vemx::sim;

namespace {

/// Parses `yaml` expecting a refusal; returns the error.
WorldError refusal(const std::string& yaml) {
  try {
    parse_world(yaml, "test.yaml");
  } catch (const WorldError& e) {
    return e;
  }
  ADD_FAILURE() << "the world was accepted";
  return WorldError("", 0, "");
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

const std::string kRoom =
    "rooms:\n"
    "  - id: left\n"
    "    kind: vegetation\n"
    "    polygon: [[-2, -2], [0, -2], [0, 2], [-2, 2], [-2, -2]]\n"
    "    doorway: [[0, -0.5], [0, 0.5]]\n";

}  // namespace

TEST(World, ShippedWorldsLoadWithEightRooms) {
  for (const std::string name : {"eight_rooms", "eight_rooms_empty", "eight_rooms_still", "noisy_tv"}) {
    const World world = load_world(name);
    EXPECT_EQ(world.name, name);
    EXPECT_EQ(world.rooms.size(), 8u) << name;
    EXPECT_EQ(world.source, "<shipped>/" + name + ".yaml");
  }
  EXPECT_EQ(shipped_world_names(), (std::vector<std::string>{"eight_rooms", "eight_rooms_empty", "eight_rooms_still", "noisy_tv"}));
}

TEST(World, EightRoomsStillIsEightRoomsWithEveryActorHeldAtItsFirstWaypoint) {
  const World moving = load_world("eight_rooms"), still = load_world("eight_rooms_still");
  ASSERT_EQ(still.rooms.size(), moving.rooms.size());
  for (std::size_t i = 0; i < moving.rooms.size(); ++i) {
    EXPECT_EQ(still.rooms[i].id, moving.rooms[i].id);
    EXPECT_EQ(still.rooms[i].kind, moving.rooms[i].kind);
  }
  EXPECT_EQ(still.walls.size(), moving.walls.size());
  EXPECT_EQ(still.objects.size(), moving.objects.size());
  ASSERT_EQ(still.actors.size(), moving.actors.size());
  ASSERT_EQ(moving.actors.size(), 5u) << "two people; two boxes and a cylinder";
  for (std::size_t i = 0; i < moving.actors.size(); ++i) {
    SCOPED_TRACE(moving.actors[i].name);
    EXPECT_EQ(still.actors[i].name, moving.actors[i].name);
    EXPECT_EQ(still.actors[i].kind, moving.actors[i].kind);
    EXPECT_EQ(still.actors[i].parts.size(), moving.actors[i].parts.size());
    ASSERT_EQ(still.actors[i].path.size(), 1u) << "one waypoint: stays in place";
    EXPECT_EQ(still.actors[i].path[0].x, moving.actors[i].path[0].x);
    EXPECT_EQ(still.actors[i].path[0].y, moving.actors[i].path[0].y);
    EXPECT_EQ(still.actors[i].spin_radps, 0.0) << "nor turns";
  }
}

TEST(World, EightRoomsAlternatesAnomalousAndPlainRoomsAroundTheRing) {
  const World world = load_world("eight_rooms");
  const std::vector<std::string> ring = {"north_east", "north_west", "west_north", "west_south",
                                         "south_west", "south_east", "east_south", "east_north"};
  const std::vector<AnomalyKind> kinds = {AnomalyKind::vegetation,     AnomalyKind::none, AnomalyKind::dynamic_people,  AnomalyKind::none,
                                          AnomalyKind::static_objects, AnomalyKind::none, AnomalyKind::dynamic_objects, AnomalyKind::none};
  ASSERT_EQ(world.rooms.size(), ring.size());
  for (std::size_t i = 0; i < ring.size(); ++i) {
    EXPECT_EQ(world.rooms[i].id, ring[i]);
    EXPECT_EQ(world.rooms[i].kind, kinds[i]) << ring[i];
    EXPECT_EQ(world.rooms[i].anomalous(), i % 2 == 0);
  }
  // The empty twin has the same walls and no contents at all.
  const World empty = load_world("eight_rooms_empty");
  EXPECT_EQ(empty.walls.size(), world.walls.size());
  EXPECT_TRUE(empty.objects.empty());
  EXPECT_TRUE(empty.actors.empty());
  for (const Room& room : empty.rooms) EXPECT_EQ(room.kind, AnomalyKind::none);
}

TEST(World, NoisyTvWorldHasAScreenOfNoise) {
  const World world = load_world("noisy_tv");
  const Room* tv_room = world.room_at({2.0, 8.0});
  ASSERT_NE(tv_room, nullptr);
  EXPECT_EQ(tv_room->kind, AnomalyKind::noisy_tv);
  int screens = 0;
  for (const StaticObject& object : world.objects) {
    if (object.kind != "screen") continue;
    ++screens;
    EXPECT_EQ(world.surfaces[std::size_t(object.parts.back().surface)].texture, TextureKind::noise);
  }
  EXPECT_EQ(screens, 1);
}

TEST(World, RoomLookupFindsTheRoomUnderAPoint) {
  const World world = load_world("eight_rooms");
  ASSERT_NE(world.room_at({2.0, 6.0}), nullptr);
  EXPECT_EQ(world.room_at({2.0, 6.0})->id, "north_east");
  EXPECT_EQ(world.room_at({2.0, 6.0})->kind, AnomalyKind::vegetation);
  EXPECT_EQ(world.room_at({-6.0, -2.0})->id, "west_south");
  EXPECT_EQ(world.room_at({-2.0, -8.9})->kind, AnomalyKind::static_objects);
  EXPECT_EQ(world.room_at({6.5, 2.0})->id, "east_north");
  EXPECT_EQ(world.room_at({0.0, 0.0}), nullptr);  // the hall
  EXPECT_EQ(world.room_at({7.0, 7.0}), nullptr);  // outside the map
  EXPECT_EQ(world.room_at({0.0, 20.0}), nullptr);
}

TEST(World, ParsesTheSquareRoomWithDefaults) {
  const World world = parse_world(vemx::test::square_room_yaml(), "square.yaml");
  ASSERT_EQ(world.walls.size(), 4u);
  EXPECT_DOUBLE_EQ(world.walls[0].height_m, 1.5);
  EXPECT_DOUBLE_EQ(world.walls[0].thickness_m, 0.1);
  EXPECT_EQ(world.walls[0].surface, world.surface_index("wall"));
  EXPECT_EQ(world.walls[1].line, 9);
  EXPECT_DOUBLE_EQ(world.bounds.min.x, -2.05);
  EXPECT_DOUBLE_EQ(world.bounds.max.y, 2.05);
  EXPECT_EQ(world.spawn_polygon.size(), 4u);  // the closing vertex is dropped
}

TEST(WorldValidation, MissingFieldNamesTheFieldAndLine) {
  const WorldError e = refusal(replaced(vemx::test::square_room_yaml(), "  - {from: [2, -2], to: [2, 2]}\n", "  - {from: [2, -2]}\n"));
  EXPECT_EQ(e.file(), "test.yaml");
  EXPECT_EQ(e.line(), 9);
  EXPECT_EQ(e.reason(), "missing field 'to'");
  EXPECT_EQ(std::string(e.what()), "test.yaml:9: missing field 'to'");

  const WorldError no_spawn = refusal(replaced(vemx::test::square_room_yaml(), "spawn:", "spawn_region:"));
  EXPECT_EQ(no_spawn.reason(), "missing field 'spawn'");
}

TEST(WorldValidation, UnknownAnomalyKindIsRefused) {
  const std::string yaml = replaced(vemx::test::square_room_yaml(), "rooms: []\n", replaced(kRoom, "vegetation", "ghosts"));
  const WorldError e = refusal(yaml);
  EXPECT_EQ(e.line(), 14);
  EXPECT_NE(e.reason().find("unknown anomaly kind 'ghosts'"), std::string::npos) << e.reason();
  EXPECT_NE(e.reason().find("dynamic_people"), std::string::npos) << "lists the known kinds: " << e.reason();
}

TEST(WorldValidation, RoomPolygonThatDoesNotCloseIsRefused) {
  const std::string yaml = replaced(vemx::test::square_room_yaml(), "rooms: []\n", replaced(kRoom, "[-2, 2], [-2, -2]]", "[-2, 2], [-2, -1.9]]"));
  const WorldError e = refusal(yaml);
  EXPECT_EQ(e.line(), 15);
  EXPECT_EQ(e.reason(), "field 'polygon': polygon does not close: last vertex (-2, -1.9) differs from first (-2, -2)");
}

TEST(WorldValidation, DoorwayMustBeOnTheRoomAndOpen) {
  const std::string base = replaced(vemx::test::square_room_yaml(), "rooms: []\n", kRoom);
  EXPECT_NO_THROW(parse_world(base, "ok.yaml"));
  const WorldError off = refusal(replaced(base, "doorway: [[0, -0.5], [0, 0.5]]", "doorway: [[-1, -0.5], [-1, 0.5]]"));
  EXPECT_EQ(off.reason(), "field 'doorway': its ends must lie on the room's polygon");
  const std::string walled = replaced(base, "rooms:", "  - {from: [0, -1], to: [0, 1]}\nrooms:");
  const WorldError blocked = refusal(walled);
  EXPECT_EQ(blocked.reason(), "field 'doorway': blocked by the wall at line 12");
}

TEST(WorldValidation, ActorPathThroughAWallIsRefused) {
  const std::string actors =
      "actors:\n"
      "  - {name: walker, kind: person, surface: crate, skin_surface: crate, legs_surface: crate,\n"
      "     path: [[0, 0], [1, 0], [3, 0]]}\n";
  const WorldError e = refusal(vemx::test::square_room_yaml("objects: []", actors));
  EXPECT_EQ(e.line(), 16);
  EXPECT_EQ(e.reason(), "field 'path': actor 'walker' would walk through the wall at line 9 between (1, 0) and (3, 0)");

  // A looping path is closed back to its start, and that segment is checked too.
  const std::string looping =
      "actors:\n"
      "  - {name: box, kind: box, size_m: [0.2, 0.2, 0.2], surface: crate, path: [[2.5, 0], [1, 0]]}\n";
  EXPECT_NE(refusal(vemx::test::square_room_yaml("objects: []", looping)).reason().find("would walk through the wall at line 9"), std::string::npos);

  // The actor's footprint counts: a path 0.1 m from the wall face is too close for a person (0.25 m).
  const std::string grazing =
      "actors:\n"
      "  - {name: walker, kind: person, surface: crate, skin_surface: crate, legs_surface: crate,\n"
      "     path: [[1.85, -1], [1.85, 1]], loop: false}\n";
  EXPECT_THROW(parse_world(vemx::test::square_room_yaml("objects: []", grazing), "t.yaml"), WorldError);
  const std::string clear =
      "actors:\n"
      "  - {name: walker, kind: person, surface: crate, skin_surface: crate, legs_surface: crate,\n"
      "     path: [[1.6, -1], [1.6, 1]], loop: false}\n";
  EXPECT_NO_THROW(parse_world(vemx::test::square_room_yaml("objects: []", clear), "t.yaml"));
}

TEST(WorldValidation, SpawnRegionOutsideTheMapIsRefused) {
  const WorldError e = refusal(replaced(vemx::test::square_room_yaml(), "[1, 1], [-1, 1]", "[5, 1], [-1, 1]"));
  EXPECT_EQ(e.line(), 15);
  EXPECT_EQ(e.reason(), "field 'spawn': vertex (5, 1) lies outside the map, whose walls span [-2.05, 2.05] x [-2.05, 2.05]");
}

TEST(WorldValidation, OtherBadValuesNameTheirField) {
  const std::string yaml = vemx::test::square_room_yaml();
  EXPECT_EQ(refusal(replaced(yaml, "{name: wall, shade: 0.78}", "{name: wall, shade: bright}")).reason(),
            "field 'shade': expected a number, got 'bright'");
  EXPECT_EQ(refusal(replaced(yaml, "{name: wall, shade: 0.78}", "{name: wall, shade: 1.5}")).reason(), "field 'shade': must be in [0, 1]");
  EXPECT_EQ(refusal(replaced(yaml, "floor_surface: floor", "floor_surface: lava")).reason(), "field 'floor_surface': unknown surface 'lava'");
  EXPECT_EQ(refusal(replaced(yaml, "{from: [-2, -2], to: [2, -2]}", "{from: [-2, -2], to: [-2, -2]}")).reason(),
            "wall has zero length: 'from' equals 'to'");
  EXPECT_EQ(refusal(replaced(yaml, "objects: []", "objects:\n  - {kind: statue, center: [0, 0]}")).reason(),
            "field 'kind': unknown object kind 'statue' (known: box, cylinder, tree, bush, screen)");
  EXPECT_EQ(refusal(replaced(yaml, "objects: []", "objects:\n  - {kind: box, center: [0, 0], size_m: [1, -1, 1], surface: crate}")).reason(),
            "field 'size_m': extents must be positive");
  EXPECT_EQ(refusal("name: [unclosed").line(), 1);
  EXPECT_EQ(refusal("- just\n- a list\n").reason(), "the world file must be a mapping with name, surfaces, walls, rooms and spawn");
}

TEST(WorldLoading, UnknownNameOrMissingFileIsRefused) {
  std::string shipped;
  for (const std::string& n : shipped_world_names()) shipped += (shipped.empty() ? "" : ", ") + n;
  try {
    load_world("no_such_world");
    FAIL() << "accepted an unknown world";
  } catch (const WorldError& e) {
    EXPECT_EQ(std::string(e.what()), "no_such_world: no shipped world of that name and no such file (shipped: " + shipped + ")");
  }
}

TEST(WorldLoading, AMistypedNameNamesTheShippedWorldsAndTheNearestWithoutALine) {
  // "eight_room:0: no shipped world of that name": no line 0, and the worlds named from the embedded list
  // (a world added to sim_backend/worlds/ is offered without a change here).
  const std::vector<std::string> names = shipped_world_names();
  ASSERT_NE(std::find(names.begin(), names.end(), "eight_rooms"), names.end());
  ASSERT_NE(std::find(names.begin(), names.end(), "noisy_tv"), names.end());
  std::string shipped;
  for (const std::string& n : names) shipped += (shipped.empty() ? "" : ", ") + n;
  auto message = [](const std::string& name) {
    try {
      load_world(name);
    } catch (const WorldError& e) {
      EXPECT_EQ(e.line(), 0);
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message("eight_room"),
            "eight_room: no shipped world of that name and no such file; did you mean eight_rooms? (shipped: " + shipped + ")");
  EXPECT_EQ(message("noisytv"), "noisytv: no shipped world of that name and no such file; did you mean noisy_tv? (shipped: " + shipped + ")");
  EXPECT_EQ(message("atlantis"), "atlantis: no shipped world of that name and no such file (shipped: " + shipped + ")") << "nothing close";
  EXPECT_EQ(message("/no/such/dir/world.yaml"), "/no/such/dir/world.yaml: no shipped world of that name and no such file (shipped: " + shipped + ")");
  // A line is shown where there is one.
  EXPECT_EQ(std::string(WorldError("w.yaml", 3, "bad").what()), "w.yaml:3: bad");
  EXPECT_EQ(std::string(WorldError("w.yaml", 0, "cannot open the world file").what()), "w.yaml: cannot open the world file");
}
