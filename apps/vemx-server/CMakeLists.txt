add_executable(vemx-server vemx_server.cpp service_notify.cpp)
target_link_libraries(vemx-server PRIVATE vemx_server vemx_tool spdlog::spdlog)
