#include "vemx/planner/occupancy_map.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>

namespace vemx::planner {

double OccupancyGrid::free_area_m2() const {
  return double(std::count(cells.begin(), cells.end(), free)) * cell_area_m2();
}

/// The OctoMap and, kept up to date from its change detection, the 2D projection over the height band:
/// each insert touches only the columns whose voxels were created or changed state.
struct OccupancyMap::Impl {
  MapConfig config;
  octomap::OcTree tree;
  OccupancyGrid grid;

  explicit Impl(MapConfig c) : config(c), tree(c.resolution_m), grid(c.resolution_m, {0, 0}, 0, 0) {
    tree.setProbHit(c.prob_hit);
    tree.setProbMiss(c.prob_miss);
    tree.setClampingThresMin(c.clamp_min);
    tree.setClampingThresMax(c.clamp_max);
    tree.enableChangeDetection(true);
  }

  /// Grows the grid (by whole padding steps, aligned to the voxel lattice) until it covers [lo, hi].
  void cover(Point2 lo, Point2 hi) {
    const double res = config.resolution_m, pad = std::max(config.padding_m, res);
    const bool empty = grid.width == 0;
    const double gx0 = grid.origin.x, gy0 = grid.origin.y;
    const double gx1 = gx0 + grid.width * res, gy1 = gy0 + grid.height * res;
    if (!empty && lo.x >= gx0 && lo.y >= gy0 && hi.x < gx1 && hi.y < gy1) return;
    // Only the sides that must grow move, each by the padding beyond what is needed.
    const double nx0 = empty || lo.x < gx0 ? std::floor((lo.x - pad) / res) * res : gx0;
    const double ny0 = empty || lo.y < gy0 ? std::floor((lo.y - pad) / res) * res : gy0;
    const double nx1 = empty || hi.x >= gx1 ? hi.x + pad : gx1;
    const double ny1 = empty || hi.y >= gy1 ? hi.y + pad : gy1;
    OccupancyGrid grown(res, {nx0, ny0}, int(std::ceil((nx1 - nx0) / res)), int(std::ceil((ny1 - ny0) / res)));
    const int dx = int(std::lround((gx0 - nx0) / res)), dy = int(std::lround((gy0 - ny0) / res));
    for (int y = 0; y < grid.height; ++y)
      std::copy_n(grid.cells.begin() + std::ptrdiff_t(y) * grid.width, grid.width,
                  grown.cells.begin() + std::ptrdiff_t(y + dy) * grown.width + dx);
    grid = std::move(grown);
  }

  /// A column is occupied if any voxel of the band is, free if any is known, unknown otherwise.
  std::int8_t column_state(const octomap::OcTreeKey& key) const {
    const octomap::key_type z0 = tree.coordToKey(config.band_min_m), z1 = tree.coordToKey(config.band_max_m);
    std::int8_t state = OccupancyGrid::unknown;
    for (octomap::key_type z = z0; z <= z1; ++z) {
      const octomap::OcTreeNode* node = tree.search(octomap::OcTreeKey(key[0], key[1], z));
      if (!node) continue;
      if (tree.isNodeOccupied(node)) return OccupancyGrid::occupied;
      state = OccupancyGrid::free;
    }
    return state;
  }

  void apply_changes() {
    const double z_min = config.band_min_m, z_max = config.band_max_m;
    for (auto it = tree.changedKeysBegin(); it != tree.changedKeysEnd(); ++it) {
      const octomap::point3d p = tree.keyToCoord(it->first);
      if (p.z() < z_min || p.z() > z_max) continue;
      const Cell cell = grid.cell_at({p.x(), p.y()});
      if (grid.contains(cell)) grid.at(cell) = column_state(it->first);
    }
    tree.resetChangeDetection();
  }
};

OccupancyMap::OccupancyMap(MapConfig config) : impl_(std::make_unique<Impl>(config)) {}
OccupancyMap::~OccupancyMap() = default;
OccupancyMap::OccupancyMap(OccupancyMap&&) noexcept = default;
OccupancyMap& OccupancyMap::operator=(OccupancyMap&&) noexcept = default;
const MapConfig& OccupancyMap::config() const { return impl_->config; }
std::size_t OccupancyMap::leaf_count() const { return impl_->tree.getNumLeafNodes(); }

void OccupancyMap::insert(const robot::LaserScan& scan, const robot::Pose2& pose) {
  const double z = impl_->config.laser_height_m;
  const double max_range = scan.range_max_m;
  octomap::Pointcloud cloud;
  cloud.reserve(scan.ranges_m.size());
  Point2 lo{pose.x_m, pose.y_m}, hi = lo;  // what this scan can touch
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const float r = scan.ranges_m[i];
    if (std::isnan(r) || (std::isinf(r) && r < 0) || (std::isfinite(r) && r < scan.range_min_m)) continue;
    // No return: a point just past the maximum range, which insertPointCloud truncates to free space only.
    const double range = std::isinf(r) ? max_range + 2 * impl_->config.resolution_m : std::min<double>(r, max_range);
    const double a = pose.yaw_rad + scan.angle_of(i);
    const double reach = std::min(range, max_range);
    lo = {std::min(lo.x, pose.x_m + reach * std::cos(a)), std::min(lo.y, pose.y_m + reach * std::sin(a))};
    hi = {std::max(hi.x, pose.x_m + reach * std::cos(a)), std::max(hi.y, pose.y_m + reach * std::sin(a))};
    cloud.push_back(float(pose.x_m + range * std::cos(a)), float(pose.y_m + range * std::sin(a)), float(z));
  }
  impl_->cover(lo, hi);
  // Lazy evaluation skips updating inner nodes on every voxel: only leaves are ever read.
  impl_->tree.insertPointCloud(cloud, octomap::point3d(float(pose.x_m), float(pose.y_m), float(z)), max_range,
                               /*lazy_eval=*/true, /*discretize=*/true);
  impl_->apply_changes();
}

OccupancyGrid OccupancyMap::project() const { return impl_->grid; }

}  // namespace vemx::planner
