#pragma once
// How vemx meets a ROS 2 robot on the wire: DDS domain, namespace, topic and frame names, and the robot's
// limits, with TurtleBot3's defaults. Names are relative to the namespace as in ROS 2 ("scan" in namespace
// "tb3_0" is the topic /tb3_0/scan, DDS topic rt/tb3_0/scan); a name starting with '/' is absolute.

#include <string>
#include <tuple>

#include "vemx/fields/fields.hpp"
#include "vemx/robot/robot.hpp"

namespace vemx::ros2 {

/// The topics, relative to the namespace (ROS 2 names without the leading "rt/" DDS prefix).
struct TopicNames {
  std::string scan = "scan";                                     ///< sensor_msgs/LaserScan, best effort
  std::string odom = "odom";                                     ///< nav_msgs/Odometry
  std::string image = "camera/image_raw";                        ///< sensor_msgs/Image (rgb8, bgr8, mono8)
  std::string compressed_image = "camera/image_raw/compressed";  ///< sensor_msgs/CompressedImage (jpeg, png)
  std::string cmd_vel = "cmd_vel";                               ///< geometry_msgs/Twist or TwistStamped
  std::string map = "map";                                       ///< nav_msgs/OccupancyGrid out, reliable + transient local
  std::string slam_map = "map";                                  ///< nav_msgs/OccupancyGrid in (robot.map_source topic)
  std::string path = "vemx/path";                                ///< nav_msgs/Path: where the robot has been
  std::string frontiers = "vemx/frontiers";                      ///< visualization_msgs/MarkerArray, coloured by bonus
  std::string goal = "vemx/goal";                                ///< geometry_msgs/PoseStamped
  std::string ssim = "vemx/ssim";                                ///< std_msgs/Float32
  std::string resume = "vemx/explore/resume";                    ///< std_msgs/Bool in: false pauses, true resumes (explore_lite's)
  // tf, tf_static and clock keep ROS 2's absolute names: /tf, /tf_static, /clock.

  static constexpr auto fields() {
    using S = TopicNames;
    using fields::name;
    return std::tuple{
        name("scan", &S::scan, "sensor_msgs/LaserScan in"),
        name("odom", &S::odom, "nav_msgs/Odometry in"),
        name("image", &S::image, "sensor_msgs/Image in"),
        name("compressed_image", &S::compressed_image, "sensor_msgs/CompressedImage in (with robot.compressed_image)"),
        name("cmd_vel", &S::cmd_vel, "geometry_msgs/Twist (or TwistStamped) out"),
        name("map", &S::map, "nav_msgs/OccupancyGrid out (vemx/map when it is slam_map and map_source is topic)"),
        name("slam_map", &S::slam_map, "nav_msgs/OccupancyGrid in, the SLAM node's map (with robot.map_source topic)"),
        name("path", &S::path, "nav_msgs/Path out"),
        name("frontiers", &S::frontiers, "visualization_msgs/MarkerArray out"),
        name("goal", &S::goal, "geometry_msgs/PoseStamped out"),
        name("ssim", &S::ssim, "std_msgs/Float32 out"),
        name("resume", &S::resume, "std_msgs/Bool in: false pauses exploration, true resumes it"),
    };
  }
};

/// The frames (REP 105): the robot's pose is map -> base when a SLAM node publishes map -> odom, otherwise
/// odom -> base.
struct FrameNames {
  std::string map = "map";
  std::string odom = "odom";
  std::string base = "base_link";  ///< TurtleBot3: odom -> base_footprint -> base_link

  static constexpr auto fields() {
    using S = FrameNames;
    using fields::name;
    return std::tuple{
        name("map", &S::map, "the global frame a SLAM node publishes map -> odom in"),
        name("odom", &S::odom, "odometry's frame"),
        name("base", &S::base, "the robot's body frame"),
    };
  }
};

/// How the robot is driven to the goals vemx chooses.
enum class Drive {
  cmd_vel,  ///< vemx's own path follower sends velocity commands on cmd_vel
  nav2,     ///< each goal goes to Nav2's NavigateToPose action, which plans, drives and recovers; no cmd_vel
};
inline constexpr fields::Choice<Drive> kDrives[] = {{Drive::cmd_vel, "cmd_vel"}, {Drive::nav2, "nav2"}};

/// Which map frontiers are searched on.
enum class MapSource {
  own,    ///< vemx's own OctoMap of the scans
  topic,  ///< the SLAM node's nav_msgs/OccupancyGrid (slam_toolbox, Cartographer) on topics.slam_map
};
inline constexpr fields::Choice<MapSource> kMapSources[] = {{MapSource::own, "own"}, {MapSource::topic, "topic"}};

struct Ros2Config {
  /// The DDS domain; -1: ROS_DOMAIN_ID from the environment, 0 without one (as ROS 2 does).
  int domain_id = -1;
  /// The robot's namespace ("" or e.g. "tb3_0"); leading and trailing '/' are ignored.
  std::string ros_namespace;
  TopicNames topics;
  FrameNames frames;
  /// geometry_msgs/TwistStamped on cmd_vel (Jazzy's TurtleBot3); false: geometry_msgs/Twist (Humble's).
  bool cmd_vel_stamped = false;
  /// Take the camera from sensor_msgs/CompressedImage instead of sensor_msgs/Image.
  bool compressed_image = false;
  /// Robot time from /clock (a simulator or a bag) instead of the wall clock.
  bool use_sim_time = false;
  Drive drive = Drive::cmd_vel;
  /// drive nav2: the NavigateToPose action server (Nav2's bt_navigator), relative to the namespace.
  std::string nav2_action = "navigate_to_pose";
  /// drive nav2: a goal not accepted or refused this long after it was sent counts as rejected.
  double nav2_answer_timeout_s = 5.0;
  MapSource map_source = MapSource::own;
  /// map_source topic: a SLAM map's cell (0-100; -1 unknown) is free up to map_free_max and occupied from
  /// map_occupied_min, unknown between: map_server's free_thresh 0.25 and occupied_thresh 0.65, which
  /// Cartographer's probabilities (free cells well above 0) need where slam_toolbox's are 0 or 100.
  int map_free_max = 25;
  int map_occupied_min = 65;
  /// No scan or no odometry for this long (robot time, or wall time while the clock stands still) stops the
  /// robot and ends the trial as sensor_timeout.
  double sensor_timeout_s = 1.0;
  /// Seconds to wait at the start for the first scan, odometry and (with a camera) image.
  double connect_timeout_s = 10.0;
  /// Commands are clamped to these (TurtleBot3 Burger: 0.22 m/s, the paper's halved 0.11; 2.84 rad/s).
  double max_linear_mps = robot::MotionLimits{}.max_linear_mps;
  double max_angular_radps = robot::MotionLimits{}.max_angular_radps;

  /// The limits the planner plans within: the speeds above, the Burger's accelerations and radius.
  robot::MotionLimits limits() const {
    robot::MotionLimits l;
    l.max_linear_mps = max_linear_mps;
    l.max_angular_radps = max_angular_radps;
    return l;
  }

  static constexpr auto fields() {
    using S = Ros2Config;
    using namespace vemx::fields;
    return std::tuple{
        number("domain_id", &S::domain_id, "", closed(-1, 232), "DDS domain; -1: ROS_DOMAIN_ID, else 0"),
        name("namespace", &S::ros_namespace, "the robot's ROS 2 namespace", true),
        section("topics", &S::topics, "topic names, relative to the namespace"),
        section("frames", &S::frames, "tf frame names"),
        flag("cmd_vel_stamped", &S::cmd_vel_stamped, "TwistStamped on cmd_vel (Jazzy); false: Twist (Humble)"),
        flag("compressed_image", &S::compressed_image, "the camera as sensor_msgs/CompressedImage"),
        flag("use_sim_time", &S::use_sim_time, "robot time from /clock"),
        choice("drive", &S::drive, kDrives, "cmd_vel: vemx's follower drives; nav2: goals to Nav2's NavigateToPose"),
        name("nav2_action", &S::nav2_action, "drive nav2: the NavigateToPose action server"),
        number("nav2_answer_timeout_s", &S::nav2_answer_timeout_s, "s", positive(), "drive nav2: a goal unanswered this long is rejected"),
        choice("map_source", &S::map_source, kMapSources, "own: vemx maps the scans; topic: frontiers on the SLAM map (topics.slam_map)"),
        number("map_free_max", &S::map_free_max, "", closed(0, 100), "map_source topic: a cell up to this is free"),
        number("map_occupied_min", &S::map_occupied_min, "", closed(0, 100), "map_source topic: a cell from this is occupied"),
        number("sensor_timeout_s", &S::sensor_timeout_s, "s", positive(), "no scan or odometry this long ends the trial"),
        number("connect_timeout_s", &S::connect_timeout_s, "s", positive(), "wait this long for the first sensor data"),
        number("max_linear_mps", &S::max_linear_mps, "m/s", positive(), "cmd_vel's forward speed is clamped to this"),
        number("max_angular_radps", &S::max_angular_radps, "rad/s", positive(), "cmd_vel's turn rate is clamped to this"),
    };
  }
};

/// The DDS domain a ROS 2 node would join: `configured` unless -1, else ROS_DOMAIN_ID, else 0. Throws
/// vemx::InvalidArgument for a ROS_DOMAIN_ID that is no domain id.
int resolve_domain_id(int configured);

}  // namespace vemx::ros2
