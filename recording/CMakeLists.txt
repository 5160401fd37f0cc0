# A trial as ROS 2 topics: the feed of vemx's view (map, path, frontiers, goal, SSIM) that the ROS 2 host
# publishes live, and a trial's MCAP recording. Brings the explorer's events and ros2_backend's messages
# together; no DDS header here.
add_library(vemx_recording src/view_feed.cpp src/trial_recording.cpp)
target_include_directories(vemx_recording PUBLIC include)
target_link_libraries(vemx_recording PUBLIC vemx_explorer vemx_ros2_backend PRIVATE vemx_common nlohmann_json::nlohmann_json spdlog::spdlog)
