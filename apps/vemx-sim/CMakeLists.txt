# Tools a person uses to look at worlds: render, map, drive, bench; ros2 (a TurtleBot3 on DDS) and rooms.
add_executable(vemx-sim vemx_sim.cpp drawing.cpp grid_navigator.cpp)
# ros2 and rooms compose the simulator with the ROS 2 emulator and the rooms file: a tool may link across.
target_link_libraries(vemx-sim PRIVATE vemx_sim_backend vemx_sim_host vemx_ros2_backend vemx_explorer vemx_tool spdlog::spdlog nlohmann_json::nlohmann_json
  opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(vemx-sim SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
