# Benchmarks: they print machine-readable figures; nothing here is asserted by a test.
add_executable(vemx-bench-protocol protocol_bench.cpp)
target_link_libraries(vemx-bench-protocol PRIVATE vemx_server vemx_client vemx_tool CLI11::CLI11 nlohmann_json::nlohmann_json)
add_executable(vemx-bench-ros2 ros2_bench.cpp)
target_link_libraries(vemx-bench-ros2 PRIVATE vemx_tool vemx_ros2_host vemx_ros2_backend vemx_ros2_msgs vemx_sim_backend vemx_explorer Eigen3::Eigen CLI11::CLI11 spdlog::spdlog
  nlohmann_json::nlohmann_json)
target_include_directories(vemx-bench-ros2 PRIVATE ${PROJECT_SOURCE_DIR}/ros2_backend/src)
add_executable(vemx-bench-soak soak_bench.cpp)
target_link_libraries(vemx-bench-soak PRIVATE vemx_client vemx_proto vemx_tool CLI11::CLI11 nlohmann_json::nlohmann_json)
add_dependencies(vemx-bench-soak vemx-server)
