#include "vemx/planner/occupancy_map.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>

namespace vemx::planner {

namespace {
constexpr double kSurfaceNudge = 0.25;  ///< of a cell, along the beam
constexpr std::uint8_t kNotClamped = 0, kClampedFree = 1, kClampedOccupied = 2;
}  // namespace

double OccupancyGrid::free_area_m2() const { return double(std::count(cells.begin(), cells.end(), free)) * cell_area_m2(); }

double OccupancyGrid::known_area_m2() const {
  return double(cells.size() - std::size_t(std::count(cells.begin(), cells.end(), unknown))) * cell_area_m2();
}

/// The OctoMap and, kept up to date from its change detection, the 2D projection over the height band:
/// each insert touches only the columns whose voxels were created or changed state. Each column counts
/// its occupied voxels, so a change never needs the rest of the column looked up.
struct OccupancyMap::Impl {
  MapConfig config;
  octomap::OcTree tree;
  OccupancyGrid grid;
  std::vector<std::uint8_t> occupied_voxels;  ///< per grid cell, voxels of the band that are occupied
  /// Per grid cell, whether its voxel in the laser's layer sits at a clamping threshold (kClampedFree,
  /// kClampedOccupied), where OctoMap's updateNode would look it up only to change nothing: most of a
  /// scan's cells, seen free many times, are skipped without the tree search.
  std::vector<std::uint8_t> layer_clamped;
  std::vector<std::uint32_t> stamp;  ///< per grid cell: last insert that traced it (dedup)
  std::uint32_t epoch = 0;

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
    std::vector<std::uint8_t> grown_counts(grown.cells.size(), 0), grown_clamped(grown.cells.size(), kNotClamped);
    const int dx = int(std::lround((gx0 - nx0) / res)), dy = int(std::lround((gy0 - ny0) / res));
    for (int y = 0; y < grid.height; ++y) {
      const std::ptrdiff_t from = std::ptrdiff_t(y) * grid.width, to = std::ptrdiff_t(y + dy) * grown.width + dx;
      std::copy_n(grid.cells.begin() + from, grid.width, grown.cells.begin() + to);
      std::copy_n(occupied_voxels.begin() + from, grid.width, grown_counts.begin() + to);
      std::copy_n(layer_clamped.begin() + from, grid.width, grown_clamped.begin() + to);
    }
    grid = std::move(grown);
    occupied_voxels = std::move(grown_counts);
    layer_clamped = std::move(grown_clamped);
    stamp.assign(grid.cells.size(), 0);
  }

  /// A column is occupied if any voxel of the band is, free if any is known, unknown otherwise. A changed
  /// key is either new (its earlier state: unknown) or has flipped between free and occupied.
  void apply_changes() {
    const double z_min = config.band_min_m, z_max = config.band_max_m;
    for (auto it = tree.changedKeysBegin(); it != tree.changedKeysEnd(); ++it) {
      const octomap::point3d p = tree.keyToCoord(it->first);
      if (p.z() < z_min || p.z() > z_max) continue;
      const Cell cell = grid.cell_at({p.x(), p.y()});
      if (!grid.contains(cell)) continue;
      const octomap::OcTreeNode* node = tree.search(it->first);
      if (!node) continue;
      const bool occupied = tree.isNodeOccupied(node);
      std::uint8_t& count = occupied_voxels[grid.index(cell)];
      if (occupied) {
        ++count;
      } else if (!it->second && count > 0) {
        --count;  // flipped from occupied to free
      }
      grid.at(cell) = count > 0 ? OccupancyGrid::occupied : OccupancyGrid::free;
    }
    tree.resetChangeDetection();
  }
};

OccupancyMap::OccupancyMap(MapConfig config) : impl_(std::make_unique<Impl>(config)) {}
OccupancyMap::~OccupancyMap() = default;
OccupancyMap::OccupancyMap(OccupancyMap&&) noexcept = default;
OccupancyMap& OccupancyMap::operator=(OccupancyMap&&) noexcept = default;
const MapConfig& OccupancyMap::config() const { return impl_->config; }

void OccupancyMap::insert(const robot::LaserScan& scan, const robot::Pose2& pose) {
  Impl& m = *impl_;
  const double res = m.config.resolution_m;
  const double max_range = scan.range_max_m;
  // The scan is planar: every beam runs in the voxel layer at the laser's height. Rays are traced in 2D
  // over that layer (Amanatides and Woo), duplicates dropped with a per-cell stamp instead of OctoMap's
  // hash set, and each voxel updated once: occupied wins where a beam ends, as in insertPointCloud.
  struct Beam {
    double x, y;
    bool hit;
  };
  std::vector<Beam> beams;
  beams.reserve(scan.ranges_m.size());
  Point2 lo{pose.x_m, pose.y_m}, hi = lo;
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const float r = scan.ranges_m[i];
    if (std::isnan(r) || (std::isinf(r) && r < 0) || (std::isfinite(r) && r < scan.range_min_m)) continue;
    const bool hit = std::isfinite(r) && r <= max_range;  // no return: free space up to the maximum range only
    // A return marks the cell just behind the surface it hit: a wall face lying on a cell boundary would
    // otherwise be marked on either side from beam to beam, leaving unknown cells beside free ones inside the
    // wall, frontiers no scan can ever clear.
    const double reach = hit ? double(r) + kSurfaceNudge * res : max_range;
    const double a = pose.yaw_rad + scan.angle_of(i);
    const Beam b{pose.x_m + reach * std::cos(a), pose.y_m + reach * std::sin(a), hit};
    lo = {std::min(lo.x, b.x), std::min(lo.y, b.y)};
    hi = {std::max(hi.x, b.x), std::max(hi.y, b.y)};
    beams.push_back(b);
  }
  m.cover(lo, hi);
  const octomap::key_type kz = m.tree.coordToKey(m.config.laser_height_m);
  const octomap::OcTreeKey origin_key = m.tree.coordToKey(octomap::point3d(float(m.grid.origin.x + res / 2), float(m.grid.origin.y + res / 2), 0.f));
  if (m.stamp.size() != m.grid.cells.size()) m.stamp.assign(m.grid.cells.size(), 0);
  m.epoch += 2;  // two fresh marks per insert; the stamps start at 0, which no insert uses
  const std::uint32_t occupied_mark = m.epoch, free_mark = m.epoch + 1;
  auto cell_of_key = [&](int kx, int ky) {
    return std::size_t(ky - int(origin_key[1])) * std::size_t(m.grid.width) + std::size_t(kx - int(origin_key[0]));
  };

  std::vector<std::pair<octomap::OcTreeKey, std::size_t>> occupied, free;  // with their grid cells
  for (const Beam& b : beams) {
    if (!b.hit) continue;
    const octomap::OcTreeKey k = m.tree.coordToKey(octomap::point3d(float(b.x), float(b.y), float(m.config.laser_height_m)));
    const std::size_t cell = cell_of_key(k[0], k[1]);
    std::uint32_t& s = m.stamp[cell];
    if (s != occupied_mark) {
      s = occupied_mark;
      occupied.emplace_back(k, cell);
    }
  }
  for (const Beam& b : beams) {
    // Walk the cells from the robot's to the one before the beam's end.
    const double ox = pose.x_m / res, oy = pose.y_m / res, ex = b.x / res, ey = b.y / res;
    int x = int(std::floor(ox)), y = int(std::floor(oy));
    const int end_x = int(std::floor(ex)), end_y = int(std::floor(ey));
    const double dx = ex - ox, dy = ey - oy;
    const int step_x = dx > 0 ? 1 : -1, step_y = dy > 0 ? 1 : -1;
    const double t_dx = dx != 0 ? std::abs(1.0 / dx) : INFINITY, t_dy = dy != 0 ? std::abs(1.0 / dy) : INFINITY;
    double t_x = dx != 0 ? (dx > 0 ? (std::floor(ox) + 1 - ox) : (ox - std::floor(ox))) * t_dx : INFINITY;
    double t_y = dy != 0 ? (dy > 0 ? (std::floor(oy) + 1 - oy) : (oy - std::floor(oy))) * t_dy : INFINITY;
    const int key_offset = int(m.tree.coordToKey(0.0));
    for (int guard = 0; !(x == end_x && y == end_y) && guard < 100000; ++guard) {
      const int kx = x + key_offset, ky = y + key_offset;
      const std::size_t cell = cell_of_key(kx, ky);
      std::uint32_t& s = m.stamp[cell];
      if (s != occupied_mark && s != free_mark) {
        s = free_mark;
        free.emplace_back(octomap::OcTreeKey(octomap::key_type(kx), octomap::key_type(ky), kz), cell);
      }
      if (t_x < t_y) {
        x += step_x;
        t_x += t_dx;
      } else {
        y += step_y;
        t_y += t_dy;
      }
      if (t_x > 1.0 && t_y > 1.0) break;  // past the end point
    }
  }
  // Lazy evaluation skips updating inner nodes on every voxel: only leaves are ever read. A voxel already at
  // the threshold the update pushes towards is left alone, as updateNode itself would leave it.
  const float clamp_min = m.tree.getClampingThresMinLog(), clamp_max = m.tree.getClampingThresMaxLog();
  auto update = [&](const octomap::OcTreeKey& key, std::size_t cell, bool hit) {
    std::uint8_t& clamped = m.layer_clamped[cell];
    if (clamped == (hit ? kClampedOccupied : kClampedFree)) return;
    const float log_odds = m.tree.updateNode(key, hit, /*lazy_eval=*/true)->getLogOdds();
    clamped = log_odds <= clamp_min ? kClampedFree : log_odds >= clamp_max ? kClampedOccupied : kNotClamped;
  };
  for (const auto& [key, cell] : free) update(key, cell, false);
  for (const auto& [key, cell] : occupied) update(key, cell, true);
  m.apply_changes();
}

OccupancyGrid OccupancyMap::project() const { return impl_->grid; }
const OccupancyGrid& OccupancyMap::grid() const { return impl_->grid; }

}  // namespace vemx::planner
