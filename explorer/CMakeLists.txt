# One trial's closed loop (robot + planner, later the episodic memory), its events and its report.
add_library(vemx_explorer src/rooms.cpp src/rooms_file.cpp src/robot_host.cpp src/trial.cpp src/trial_request.cpp src/report.cpp src/map_figure.cpp src/nav2_map.cpp src/settings.cpp src/visual_memory.cpp)
target_include_directories(vemx_explorer PUBLIC include)
target_include_directories(vemx_explorer SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(vemx_explorer
  PUBLIC vemx_common vemx_robot vemx_fields vemx_model_store vemx_planner vemx_memory nlohmann_json::nlohmann_json
  PRIVATE yaml-cpp opencv_core opencv_imgproc opencv_imgcodecs)
