add_executable(vemx vemx.cpp)
target_link_libraries(vemx PRIVATE vemx_client vemx_experiment vemx_common vemx_tool nlohmann_json::nlohmann_json)
