#pragma once
// Triangle meshes built from a world's parts. Physics and the camera both use them, so the laser
// sees exactly what the camera sees.

#include <array>
#include <vector>

#include "vemx/sim_backend/world.hpp"

namespace vemx::sim {

struct Vertex {
  float position[3];
  float normal[3];
  float uv[2];
};

/// Triangles (three vertices each) painted with one surface.
struct SurfaceBatch {
  int surface = 0;
  std::vector<Vertex> vertices;
};

/// Batches indexed by surface; empty batches are kept so that index == surface.
using SceneMesh = std::vector<SurfaceBatch>;

SceneMesh empty_mesh(const World& world);
/// Appends one part; `texture_scale_m` is the surface's metres per texture repeat.
void append_part(SceneMesh& mesh, const Part& part, double texture_scale_m);
/// A wall as a box, lengthened by its thickness so that walls meeting at a corner close it.
Part wall_part(const Wall& wall);

/// Walls and static objects (what collides), in the world frame.
SceneMesh build_static_solids(const World& world);
/// The floor under the whole map (rendered only: nothing drives through it).
SceneMesh build_floor(const World& world);
/// One actor's parts in its own frame.
SceneMesh build_actor(const World& world, const Actor& actor);

/// Every triangle's corners, for collision shapes.
std::vector<std::array<double, 3>> triangle_corners(const SceneMesh& mesh);

}  // namespace vemx::sim
