#include "physics.hpp"

#include <btBulletCollisionCommon.h>

#include <cmath>

#include "scene.hpp"

namespace vemx::sim {

namespace {

/// Owns a triangle mesh and the BVH shape over it (the shape keeps a pointer into the mesh).
struct MeshShape {
  std::unique_ptr<btTriangleMesh> mesh;
  std::unique_ptr<btBvhTriangleMeshShape> shape;
};

MeshShape make_mesh_shape(const std::vector<std::array<double, 3>>& corners) {
  MeshShape out;
  out.mesh = std::make_unique<btTriangleMesh>(/*use32bitIndices=*/true, /*use4componentVertices=*/false);
  for (std::size_t i = 0; i + 2 < corners.size(); i += 3) {
    const auto& a = corners[i];
    const auto& b = corners[i + 1];
    const auto& c = corners[i + 2];
    out.mesh->addTriangle(btVector3(a[0], a[1], a[2]), btVector3(b[0], b[1], b[2]), btVector3(c[0], c[1], c[2]),
                          /*removeDuplicateVertices=*/false);
  }
  out.shape = std::make_unique<btBvhTriangleMeshShape>(out.mesh.get(), /*useQuantizedAabbCompression=*/true);
  return out;
}

btTransform planar_transform(double x, double y, double z, double yaw) {
  btTransform t;
  t.setIdentity();
  t.setOrigin(btVector3(x, y, z));
  t.setRotation(btQuaternion(btVector3(0, 0, 1), yaw));
  return t;
}

/// Reports whether any contact point penetrates (distance below zero); touching is not a collision.
struct PenetrationCallback : btCollisionWorld::ContactResultCallback {
  bool penetrates = false;
  btScalar addSingleResult(btManifoldPoint& point, const btCollisionObjectWrapper*, int, int, const btCollisionObjectWrapper*, int, int) override {
    if (point.getDistance() < 0) penetrates = true;
    return 0;
  }
};

}  // namespace

struct Physics::Impl {
  btDefaultCollisionConfiguration configuration;
  btCollisionDispatcher dispatcher{&configuration};
  btDbvtBroadphase broadphase;
  btCollisionWorld world{&dispatcher, &broadphase, &configuration};

  MeshShape static_shape;
  btCollisionObject static_object;
  std::vector<MeshShape> actor_shapes;
  std::vector<std::unique_ptr<btCollisionObject>> actor_objects;

  double robot_half_height = 0.0;
  btCylinderShapeZ robot_shape;
  btCollisionObject robot_object;

  Impl(double radius, double height) : robot_half_height(height / 2), robot_shape(btVector3(radius, radius, height / 2)) {}

  void place_robot(const robot::Pose2& pose) {
    // Lifted 1 cm so that the base never grazes the floor plane of a mesh lying at z = 0.
    robot_object.setWorldTransform(planar_transform(pose.x_m, pose.y_m, robot_half_height + 0.01, pose.yaw_rad));
  }
};

Physics::Physics(const World& world, double robot_radius_m, double robot_height_m) : impl_(std::make_unique<Impl>(robot_radius_m, robot_height_m)) {
  impl_->static_shape = make_mesh_shape(triangle_corners(build_static_solids(world)));
  impl_->static_object.setCollisionShape(impl_->static_shape.shape.get());
  impl_->static_object.setWorldTransform(planar_transform(0, 0, 0, 0));
  impl_->world.addCollisionObject(&impl_->static_object);

  for (const Actor& actor : world.actors) {
    impl_->actor_shapes.push_back(make_mesh_shape(triangle_corners(build_actor(world, actor))));
    auto object = std::make_unique<btCollisionObject>();
    object->setCollisionShape(impl_->actor_shapes.back().shape.get());
    object->setCollisionFlags(object->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
    const Vec2 start = actor.path.front();
    object->setWorldTransform(planar_transform(start.x, start.y, 0, 0));
    impl_->world.addCollisionObject(object.get());
    impl_->actor_objects.push_back(std::move(object));
  }
  impl_->robot_object.setCollisionShape(&impl_->robot_shape);
}

Physics::~Physics() {
  for (auto& object : impl_->actor_objects) impl_->world.removeCollisionObject(object.get());
  impl_->world.removeCollisionObject(&impl_->static_object);
}

void Physics::set_actor_pose(std::size_t actor, Vec2 position, double yaw_rad) {
  btCollisionObject* object = impl_->actor_objects.at(actor).get();
  object->setWorldTransform(planar_transform(position.x, position.y, 0, yaw_rad));
  impl_->world.updateSingleAabb(object);
}

bool Physics::robot_collides(const robot::Pose2& pose) {
  impl_->place_robot(pose);
  PenetrationCallback callback;
  impl_->world.contactTest(&impl_->robot_object, callback);
  return callback.penetrates;
}

bool Physics::actor_hits_robot(std::size_t actor, Vec2 position, double yaw_rad, const robot::Pose2& robot_pose) {
  btCollisionObject* object = impl_->actor_objects.at(actor).get();
  const btTransform previous = object->getWorldTransform();
  object->setWorldTransform(planar_transform(position.x, position.y, 0, yaw_rad));
  impl_->place_robot(robot_pose);
  PenetrationCallback callback;
  impl_->world.contactPairTest(&impl_->robot_object, object, callback);
  object->setWorldTransform(previous);
  return callback.penetrates;
}

double Physics::cast_ray(const std::array<double, 3>& origin, double yaw_rad, double max_range_m) {
  const btVector3 from(origin[0], origin[1], origin[2]);
  const btVector3 to = from + btVector3(std::cos(yaw_rad), std::sin(yaw_rad), 0) * max_range_m;
  btCollisionWorld::ClosestRayResultCallback callback(from, to);
  impl_->world.rayTest(from, to, callback);
  return callback.hasHit() ? callback.m_closestHitFraction * max_range_m : -1.0;
}

}  // namespace vemx::sim
