#include "scene.hpp"

#include <cmath>
#include <numbers>

#include "geometry.hpp"

namespace vemx::sim {

namespace {

constexpr int kCylinderSegments = 16;

void push_quad(std::vector<Vertex>& out, const std::array<std::array<double, 3>, 4>& corners, const std::array<double, 3>& normal,
               const std::array<std::array<double, 2>, 4>& uvs) {
  // Corners in counter-clockwise order seen from the side the normal points to.
  constexpr int order[6] = {0, 1, 2, 0, 2, 3};
  for (int k : order) {
    Vertex v{};
    for (int i = 0; i < 3; ++i) {
      v.position[i] = float(corners[k][i]);
      v.normal[i] = float(normal[i]);
    }
    v.uv[0] = float(uvs[k][0]);
    v.uv[1] = float(uvs[k][1]);
    out.push_back(v);
  }
}

void append_box(std::vector<Vertex>& out, const Part& part, double tex) {
  const double hx = part.size_m[0] / 2, hy = part.size_m[1] / 2;
  const double z0 = part.elevation_m, z1 = part.elevation_m + part.size_m[2];
  const double c = std::cos(part.yaw_rad), s = std::sin(part.yaw_rad);
  auto world = [&](double lx, double ly, double z) {
    return std::array<double, 3>{part.center.x + c * lx - s * ly, part.center.y + s * lx + c * ly, z};
  };
  auto dir = [&](double lx, double ly) { return std::array<double, 3>{c * lx - s * ly, s * lx + c * ly, 0.0}; };
  // Side faces: u runs along the face in metres, v up the face.
  struct Side {
    double ax, ay, bx, by, nx, ny, length;
  };
  const Side sides[4] = {
      {hx, -hy, hx, hy, 1, 0, 2 * hy},
      {hx, hy, -hx, hy, 0, 1, 2 * hx},
      {-hx, hy, -hx, -hy, -1, 0, 2 * hy},
      {-hx, -hy, hx, -hy, 0, -1, 2 * hx},
  };
  for (const Side& side : sides) {
    push_quad(out, {world(side.ax, side.ay, z0), world(side.bx, side.by, z0), world(side.bx, side.by, z1), world(side.ax, side.ay, z1)},
              dir(side.nx, side.ny), {{{0, z0 / tex}, {side.length / tex, z0 / tex}, {side.length / tex, z1 / tex}, {0, z1 / tex}}});
  }
  const double u0 = -hx / tex, u1 = hx / tex, v0 = -hy / tex, v1 = hy / tex;
  push_quad(out, {world(-hx, -hy, z1), world(hx, -hy, z1), world(hx, hy, z1), world(-hx, hy, z1)}, {0, 0, 1},
            {{{u0, v0}, {u1, v0}, {u1, v1}, {u0, v1}}});
  push_quad(out, {world(-hx, hy, z0), world(hx, hy, z0), world(hx, -hy, z0), world(-hx, -hy, z0)}, {0, 0, -1},
            {{{u0, v1}, {u1, v1}, {u1, v0}, {u0, v0}}});
}

void append_cylinder(std::vector<Vertex>& out, const Part& part, double tex) {
  const double r = part.size_m[0] / 2;
  const double z0 = part.elevation_m, z1 = part.elevation_m + part.size_m[2];
  const double step = 2 * std::numbers::pi / kCylinderSegments;
  for (int i = 0; i < kCylinderSegments; ++i) {
    const double a0 = part.yaw_rad + i * step, a1 = a0 + step, mid = a0 + step / 2;
    const std::array<double, 3> p0{part.center.x + r * std::cos(a0), part.center.y + r * std::sin(a0), 0};
    const std::array<double, 3> p1{part.center.x + r * std::cos(a1), part.center.y + r * std::sin(a1), 0};
    const double s0 = i * step * r / tex, s1 = (i + 1) * step * r / tex;
    push_quad(out, {{{p0[0], p0[1], z0}, {p1[0], p1[1], z0}, {p1[0], p1[1], z1}, {p0[0], p0[1], z1}}}, {std::cos(mid), std::sin(mid), 0},
              {{{s0, z0 / tex}, {s1, z0 / tex}, {s1, z1 / tex}, {s0, z1 / tex}}});
    // Caps as fans around the centre (a degenerate quad keeps one emitting routine).
    const std::array<double, 3> c_top{part.center.x, part.center.y, z1}, c_bottom{part.center.x, part.center.y, z0};
    auto uv = [&](const std::array<double, 3>& p) { return std::array<double, 2>{(p[0] - part.center.x) / tex, (p[1] - part.center.y) / tex}; };
    const std::array<double, 3> t0{p0[0], p0[1], z1}, t1{p1[0], p1[1], z1}, b0{p0[0], p0[1], z0}, b1{p1[0], p1[1], z0};
    push_quad(out, {c_top, t0, t1, c_top}, {0, 0, 1}, {uv(c_top), uv(t0), uv(t1), uv(c_top)});
    out.resize(out.size() - 3);  // drop the degenerate second triangle
    push_quad(out, {c_bottom, b1, b0, c_bottom}, {0, 0, -1}, {uv(c_bottom), uv(b1), uv(b0), uv(c_bottom)});
    out.resize(out.size() - 3);
  }
}

}  // namespace

SceneMesh empty_mesh(const World& world) {
  SceneMesh mesh(world.surfaces.size());
  for (std::size_t i = 0; i < mesh.size(); ++i) mesh[i].surface = int(i);
  return mesh;
}

void append_part(SceneMesh& mesh, const Part& part, double texture_scale_m) {
  std::vector<Vertex>& out = mesh[std::size_t(part.surface)].vertices;
  if (part.shape == ShapeKind::box) {
    append_box(out, part, texture_scale_m);
  } else {
    append_cylinder(out, part, texture_scale_m);
  }
}

Part wall_part(const Wall& wall) {
  const Vec2 d = sub(wall.to, wall.from);
  return Part{ShapeKind::box,
              scale(add(wall.from, wall.to), 0.5),
              std::atan2(d.y, d.x),
              0.0,
              {std::hypot(d.x, d.y) + wall.thickness_m, wall.thickness_m, wall.height_m},
              wall.surface};
}

SceneMesh build_static_solids(const World& world) {
  SceneMesh mesh = empty_mesh(world);
  for (const Wall& wall : world.walls) append_part(mesh, wall_part(wall), world.surfaces[std::size_t(wall.surface)].texture_scale_m);
  for (const StaticObject& object : world.objects)
    for (const Part& part : object.parts) append_part(mesh, part, world.surfaces[std::size_t(part.surface)].texture_scale_m);
  return mesh;
}

SceneMesh build_floor(const World& world) {
  SceneMesh mesh = empty_mesh(world);
  const Bounds& b = world.bounds;
  const double tex = world.surfaces[std::size_t(world.floor_surface)].texture_scale_m;
  push_quad(mesh[std::size_t(world.floor_surface)].vertices,
            {{{b.min.x, b.min.y, 0}, {b.max.x, b.min.y, 0}, {b.max.x, b.max.y, 0}, {b.min.x, b.max.y, 0}}}, {0, 0, 1},
            {{{b.min.x / tex, b.min.y / tex}, {b.max.x / tex, b.min.y / tex}, {b.max.x / tex, b.max.y / tex}, {b.min.x / tex, b.max.y / tex}}});
  return mesh;
}

SceneMesh build_actor(const World& world, const Actor& actor) {
  SceneMesh mesh = empty_mesh(world);
  for (const Part& part : actor.parts) append_part(mesh, part, world.surfaces[std::size_t(part.surface)].texture_scale_m);
  return mesh;
}

std::vector<std::array<double, 3>> triangle_corners(const SceneMesh& mesh) {
  std::vector<std::array<double, 3>> corners;
  for (const SurfaceBatch& batch : mesh)
    for (const Vertex& v : batch.vertices) corners.push_back({v.position[0], v.position[1], v.position[2]});
  return corners;
}

}  // namespace vemx::sim
