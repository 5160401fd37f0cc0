#pragma once
// The transforms of /tf and /tf_static as tf2 keeps them: a tree in which each frame has one parent, the
// latest transform per edge (vemx needs the robot's current pose, not a history). Composed with Eigen.

#include <Eigen/Geometry>
#include <map>
#include <optional>
#include <string>

#include "rejection.hpp"

namespace vemx::ros2 {

class TfTree {
 public:
  /// Sets parent -> child (a frame's latest parent wins, as in tf2). Refused with the reason, changing
  /// nothing, where it would make a loop: the child is the parent or one of its ancestors.
  std::optional<Rejection> set(const std::string& parent, const std::string& child, const Eigen::Isometry3d& parent_from_child, bool is_static);
  /// The pose of `frame` in `root` (root_from_frame), walking up from `frame`; nothing if `root` is not one
  /// of its ancestors.
  std::optional<Eigen::Isometry3d> lookup(const std::string& root, const std::string& frame) const;
  bool has(const std::string& frame) const { return edges_.count(frame) != 0; }
  std::size_t size() const { return edges_.size(); }

 private:
  struct Edge {
    std::string parent;
    Eigen::Isometry3d parent_from_child;
    bool is_static = false;
  };
  static constexpr int kMaxDepth = 64;
  std::map<std::string, Edge> edges_;  // keyed by child
};

}  // namespace vemx::ros2
