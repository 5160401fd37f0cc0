# vemx-server: the listener and its sessions (transport), the request handler (the protocol's requests, no
# sockets), the wire mapping, typed failures and their wire codes, the trial manager, the stream hub and the
# trial store.
# Its trials run on the explorer::RobotHosts its config allows: the simulator's (sim_host), a ROS 2 robot's (ros2_host).
find_package(Boost 1.74 REQUIRED)
find_package(SQLite3 REQUIRED)
add_library(vemx_server src/config.cpp src/sqlite_db.cpp src/trial_store.cpp src/memory_registry.cpp src/held_out.cpp src/stream_hub.cpp src/trial_manager.cpp src/trial_observers.cpp src/trial_run.cpp src/trial_ends.cpp src/errors.cpp
  src/wire_mapping.cpp src/request_handler.cpp src/session.cpp src/server.cpp src/data_lock.cpp src/worlds_folder.cpp)
target_include_directories(vemx_server PUBLIC include)
# clang 14's UBSan cannot compile C++20 coroutines ("Cannot represent a difference across sections"): the
# sessions and the listener, the only coroutines, keep ASan without it in the sanitizer build.
if(VEMX_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  set_source_files_properties(src/session.cpp src/server.cpp PROPERTIES COMPILE_OPTIONS "-fno-sanitize=undefined")
endif()
target_compile_definitions(vemx_server PRIVATE VEMX_SHIPPED_MODELS_DIR="${PROJECT_SOURCE_DIR}/model_store/defaults")
target_link_libraries(vemx_server
  PUBLIC vemx_common vemx_proto vemx_explorer vemx_model_store vemx_ros2_backend
  PRIVATE vemx_sim_host vemx_ros2_host vemx_recording vemx_memory Boost::headers OpenSSL::SSL SQLite::SQLite3 yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json)
