# A ROS 2 robot as a robot host (explorer::RobotHost) for vemx-server: the trial's robot over DDS, the rooms of
# a rooms file, lstm-learning's baseline clips from the simulator's training world, and vemx's view of the
# trial for RViz2 and Foxglove. No DDS header here: ros2_backend keeps them.
add_library(vemx_ros2_host src/ros2_host.cpp)
target_include_directories(vemx_ros2_host PUBLIC include)
target_link_libraries(vemx_ros2_host PUBLIC vemx_explorer vemx_ros2_backend PRIVATE vemx_recording vemx_sim_host spdlog::spdlog)
