add_executable(vemx-memory vemx_memory.cpp)
target_link_libraries(vemx-memory PRIVATE vemx_memory vemx_model_store vemx_sim_backend vemx_ros2_backend vemx_tool nlohmann_json::nlohmann_json
  opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
target_include_directories(vemx-memory SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# vemx-train drives the simulator for its training data, vemx-memory rooms scores clips from each room, and
# both read real footage (a video with OpenCV, a bag's camera frames with ros2_backend): tools that bring the
# libraries together.
add_executable(vemx-train vemx_train.cpp)
target_link_libraries(vemx-train PRIVATE vemx_memory vemx_sim_backend vemx_model_store vemx_ros2_backend vemx_tool spdlog::spdlog opencv_core opencv_imgproc opencv_videoio)
target_include_directories(vemx-train SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
