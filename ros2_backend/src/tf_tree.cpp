#include "tf_tree.hpp"

namespace vemx::ros2 {

std::optional<Rejection> TfTree::set(const std::string& parent, const std::string& child, const Eigen::Isometry3d& parent_from_child,
                                     bool is_static) {
  if (parent.empty() || child.empty()) return Rejection{"transforms: a frame id is empty", "'" + parent + "' -> '" + child + "'"};
  if (parent == child) return Rejection{"transforms: a frame that is its own parent", child + " -> " + child};
  // Walking up from the new parent must not reach the child.
  std::string frame = parent;
  for (int depth = 0; depth < kMaxDepth; ++depth) {
    if (frame == child)
      return Rejection{"transforms: a transform that makes a loop", parent + " -> " + child + " (" + child + " is an ancestor of " + parent + ")"};
    const auto it = edges_.find(frame);
    if (it == edges_.end()) break;
    frame = it->second.parent;
  }
  edges_[child] = Edge{parent, parent_from_child, is_static};
  return std::nullopt;
}

std::optional<Eigen::Isometry3d> TfTree::lookup(const std::string& root, const std::string& frame) const {
  Eigen::Isometry3d root_from_frame = Eigen::Isometry3d::Identity();
  std::string current = frame;
  for (int depth = 0; depth <= kMaxDepth; ++depth) {
    if (current == root) return root_from_frame;
    const auto it = edges_.find(current);
    if (it == edges_.end()) return std::nullopt;
    root_from_frame = it->second.parent_from_child * root_from_frame;
    current = it->second.parent;
  }
  return std::nullopt;
}

}  // namespace vemx::ros2
