add_executable(vemx_sim_tests
  sim_backend/world_test.cpp
  sim_backend/physics_test.cpp
  sim_backend/sim_robot_test.cpp
  sim_backend/camera_test.cpp)
target_link_libraries(vemx_sim_tests PRIVATE vemx_sim_backend GTest::gtest_main)
target_include_directories(vemx_sim_tests PRIVATE ${PROJECT_SOURCE_DIR}/sim_backend/src)
gtest_discover_tests(vemx_sim_tests DISCOVERY_TIMEOUT 60)

add_executable(vemx_robot_tests robot/types_test.cpp)
target_link_libraries(vemx_robot_tests PRIVATE vemx_robot GTest::gtest_main)
gtest_discover_tests(vemx_robot_tests)

add_test(NAME vemx_sim_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_backend/cli_test.sh $<TARGET_FILE:vemx-sim>)

add_executable(vemx_planner_tests
  planner/occupancy_map_test.cpp
  planner/costmap_test.cpp
  planner/frontier_test.cpp
  planner/path_search_test.cpp
  planner/follower_test.cpp
  planner/curiosity_test.cpp
  planner/exploration_test.cpp
  planner/config_test.cpp)
target_link_libraries(vemx_planner_tests PRIVATE vemx_planner vemx_sim_backend GTest::gtest_main)
gtest_discover_tests(vemx_planner_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS sanitize)

add_executable(vemx_explorer_tests explorer/rooms_test.cpp explorer/report_test.cpp explorer/trial_test.cpp explorer/settings_test.cpp
  explorer/curiosity_claim_test.cpp explorer/score_setting_test.cpp)
target_link_libraries(vemx_explorer_tests PRIVATE vemx_explorer vemx_sim_backend vemx_sim_host vemx_memory vemx_model_store GTest::gtest_main)
target_compile_definitions(vemx_explorer_tests PRIVATE VEMX_SHIPPED_MODELS_DIR="${PROJECT_SOURCE_DIR}/model_store/defaults")
gtest_discover_tests(vemx_explorer_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS sanitize)

add_test(NAME vemx_explore_cli
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/explorer/cli_test.sh $<TARGET_FILE:vemx-explore> ${PROJECT_SOURCE_DIR}/explorer/report.schema.json
          ${PROJECT_SOURCE_DIR}/model_store/defaults)
# The maps people look at: map.png as a figure, map.pgm + map.yaml as Nav2's map_saver writes them.
add_executable(vemx_map_tests explorer/map_figure_test.cpp)
target_include_directories(vemx_map_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(vemx_map_tests PRIVATE vemx_explorer opencv_core opencv_imgcodecs GTest::gtest_main)
gtest_discover_tests(vemx_map_tests)
add_test(NAME vemx_map_files COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/explorer/map_files_test.sh $<TARGET_FILE:vemx-explore> $<TARGET_FILE:vemx-sim>
  ${PROJECT_SOURCE_DIR}/sim_backend/worlds/eight_rooms.yaml)
add_test(NAME vemx_memory_eval_plot
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/memory/eval_plot_test.sh $<TARGET_FILE:vemx-memory> $<TARGET_FILE:vemx-sim> $<TARGET_FILE:vemx-explore>
          ${PROJECT_SOURCE_DIR}/model_store/defaults/baseline-convlstm.pt)

add_executable(vemx_memory_tests memory/memory_test.cpp memory/hyperparameters_test.cpp memory/novelty_model_test.cpp
  memory/architectures_doc_test.cpp memory/novelty_threshold_test.cpp memory/novelty_score_test.cpp memory/motion_score_test.cpp memory/convlstm_code_test.cpp)
# The motion control renders a small room with the simulator and scores it with the shipped ConvLSTM.
target_link_libraries(vemx_memory_tests PRIVATE vemx_memory vemx_sim_backend vemx_model_store GTest::gtest_main)
target_compile_definitions(vemx_memory_tests PRIVATE VEMX_SHIPPED_MODELS_DIR="${PROJECT_SOURCE_DIR}/model_store/defaults")
# The architectures' section of the protocol's manual, which architectures_doc_test holds to the registry.
target_compile_definitions(vemx_memory_tests PRIVATE VEMX_PROTOCOL_MD="${PROJECT_SOURCE_DIR}/proto/PROTOCOL.md")
gtest_discover_tests(vemx_memory_tests DISCOVERY_TIMEOUT 120)
add_test(NAME vemx_memory_ssim_peer
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/memory/ssim_peer_test.sh $<TARGET_FILE:vemx-memory> $<TARGET_FILE:vemx-sim>)

add_executable(vemx_model_store_tests model_store/store_test.cpp)
target_link_libraries(vemx_model_store_tests PRIVATE vemx_model_store GTest::gtest_main)
gtest_discover_tests(vemx_model_store_tests)
add_test(NAME vemx_memory_cli
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/memory/memory_cli_test.sh $<TARGET_FILE:vemx-train> $<TARGET_FILE:vemx-memory> $<TARGET_FILE:vemx-sim>
          ${PROJECT_SOURCE_DIR}/model_store/defaults/baseline-convlstm.pt ${PROJECT_SOURCE_DIR}/model_store/defaults/baseline-vae.pt)

add_executable(vemx_proto_tests proto/proto_test.cpp)
target_link_libraries(vemx_proto_tests PRIVATE vemx_proto GTest::gtest_main)
target_compile_definitions(vemx_proto_tests PRIVATE VEMX_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/proto/golden")
gtest_discover_tests(vemx_proto_tests PROPERTIES LABELS sanitize)
add_test(NAME vemx_golden_frames_match_python
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/make_golden_frames.py ${VEMX_PROTO_PYTHON_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/proto/golden --check)

add_executable(vemx_server_tests server/server_test.cpp)
target_link_libraries(vemx_server_tests PRIVATE vemx_server vemx_client vemx_memory vemx_model_store GTest::gtest_main nlohmann_json::nlohmann_json)
gtest_discover_tests(vemx_server_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS sanitize)
add_executable(vemx_request_handler_tests server/request_handler_test.cpp)
target_link_libraries(vemx_request_handler_tests PRIVATE vemx_server vemx_model_store GTest::gtest_main nlohmann_json::nlohmann_json)
gtest_discover_tests(vemx_request_handler_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS sanitize)
add_test(NAME vemx_docker_files COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/docker/docker_files_test.sh ${PROJECT_SOURCE_DIR})
# The Docker image built and run (about 20 min on 2 cores from a clean state): label docker_image, which
# scripts/test runs as its own step after the suite (ctest -LE docker_image leaves it out); exit 77, skipped,
# where docker.io is missing or no Docker engine can start.
add_test(NAME vemx_docker_image COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/docker/docker_image_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(vemx_docker_image PROPERTIES LABELS docker_image SKIP_RETURN_CODE 77 TIMEOUT 3600 RUN_SERIAL TRUE)
add_test(NAME vemx_server_cli
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/server/server_cli_test.sh $<TARGET_FILE:vemx-server> $<TARGET_FILE:vemx>
          ${PROJECT_SOURCE_DIR}/explorer/report.schema.json ${PROJECT_SOURCE_DIR}/python
          $<TARGET_FILE:vemx-memory> ${PROJECT_SOURCE_DIR}/model_store/defaults)
set_tests_properties(vemx_server_cli PROPERTIES TIMEOUT 300)
# `cmake --install` into a staging folder: the package's files, found where they are installed.
add_test(NAME vemx_install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/packaging/install_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(vemx_install PROPERTIES TIMEOUT 300)
# The Python package, pip-installed, its pytest suite against a real server.
add_test(NAME vemx_python COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/python/python_package_test.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:vemx-server>
                                  ${VEMX_PROTO_PYTHON_DIR})
set_tests_properties(vemx_python PROPERTIES TIMEOUT 600)
# systemd's Type=notify, as packaging/vemx-server.service.in uses it.
add_test(NAME vemx_service_notify COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/server/service_notify_test.py $<TARGET_FILE:vemx-server>)
set_tests_properties(vemx_service_notify PROPERTIES TIMEOUT 120)
add_test(NAME vemx_same_report
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/server/same_report_test.sh $<TARGET_FILE:vemx-server> $<TARGET_FILE:vemx> $<TARGET_FILE:vemx-explore>)
set_tests_properties(vemx_same_report PROPERTIES TIMEOUT 300)

add_executable(vemx_experiment_tests experiment/fisher_test.cpp experiment/plan_test.cpp experiment/outputs_test.cpp)
target_link_libraries(vemx_experiment_tests PRIVATE vemx_experiment GTest::gtest_main)
gtest_discover_tests(vemx_experiment_tests)
add_test(NAME vemx_experiment_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/experiment/experiment_cli_test.sh $<TARGET_FILE:vemx>
  $<TARGET_FILE:vemx-server> ${PROJECT_SOURCE_DIR}/model_store/defaults/baseline-convlstm.pt)
set_tests_properties(vemx_experiment_cli PROPERTIES TIMEOUT 300)
# The plotting scripts on the system's interpreter, with a python3 without matplotlib first on PATH.
add_test(NAME vemx_plot_scripts COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/experiment/plot_scripts_test.sh ${PROJECT_SOURCE_DIR}/scripts)
# vemx against servers of its own on loopback: --version, integer options, settings refusals, a failed trial's
# reason, a server killed under a watch and an experiment, a resume with other settings, --collect's figures.
add_test(NAME vemx_client_cli
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/client/vemx_cli_test.sh $<TARGET_FILE:vemx> $<TARGET_FILE:vemx-server> $<TARGET_FILE:vemx-explore>
          $<TARGET_FILE:vemx-sim> $<TARGET_FILE:vemx-memory> $<TARGET_FILE:vemx-train> $<TARGET_FILE:vemx-bench-protocol>
          $<TARGET_FILE:vemx-bench-ros2> $<TARGET_FILE:vemx-bench-soak>)
set_tests_properties(vemx_client_cli PROPERTIES TIMEOUT 300)
# A one-node Slurm cluster of its own (tests/support/slurm_cluster.sh); exit 77, skipped, where it cannot start.
add_test(NAME vemx_experiment_slurm COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/experiment/slurm_test.sh $<TARGET_FILE:vemx>)
set_tests_properties(vemx_experiment_slurm PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77 LABELS slurm)

add_executable(vemx_common_tests common/common_test.cpp)
target_link_libraries(vemx_common_tests PRIVATE vemx_common vemx_tool GTest::gtest_main)
target_compile_definitions(vemx_common_tests PRIVATE VEMX_PROJECT_VERSION="${PROJECT_VERSION}")
gtest_discover_tests(vemx_common_tests DISCOVERY_TIMEOUT 60)

add_test(NAME vemx_format COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/format_check.sh ${PROJECT_SOURCE_DIR})
# DESIGN.md §2's layout: no main() in a library folder, targets and include paths named after their folder, folders one way.
add_test(NAME vemx_layout COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/layout_check.py ${PROJECT_SOURCE_DIR})

add_executable(vemx_ros2_tests ros2_backend/ros2_robot_test.cpp)
target_link_libraries(vemx_ros2_tests PRIVATE vemx_ros2_backend vemx_sim_backend GTest::gtest_main)
gtest_discover_tests(vemx_ros2_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
add_executable(cmd_vel_probe ros2_backend/cmd_vel_probe.cpp)
target_link_libraries(cmd_vel_probe PRIVATE vemx_ros2_backend vemx_ros2_msgs Eigen3::Eigen)
target_include_directories(cmd_vel_probe PRIVATE ${PROJECT_SOURCE_DIR}/ros2_backend/src)
add_executable(vemx_nav2_action_tests ros2_backend/nav2_action_test.cpp)
target_link_libraries(vemx_nav2_action_tests PRIVATE vemx_ros2_backend vemx_ros2_msgs Eigen3::Eigen spdlog::spdlog GTest::gtest_main)
target_include_directories(vemx_nav2_action_tests PRIVATE ${PROJECT_SOURCE_DIR}/ros2_backend/src)
gtest_discover_tests(vemx_nav2_action_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60)
add_executable(resume_pub ros2_backend/resume_pub.cpp)
target_link_libraries(resume_pub PRIVATE vemx_ros2_backend vemx_ros2_msgs Eigen3::Eigen)
target_include_directories(resume_pub PRIVATE ${PROJECT_SOURCE_DIR}/ros2_backend/src)
# A DDS graph view from Cyclone's own discovery topics: what a graph tool lists of vemx's endpoints.
add_executable(dds_graph ros2_backend/dds_graph.cpp)
target_link_libraries(dds_graph PRIVATE CycloneDDS::ddsc nlohmann_json::nlohmann_json)
add_test(NAME vemx_ros2_server
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ros2_backend/ros2_server_test.sh $<TARGET_FILE:vemx-server> $<TARGET_FILE:vemx> $<TARGET_FILE:vemx-sim>
          $<TARGET_FILE:cmd_vel_probe> ${PROJECT_SOURCE_DIR}/explorer/report.schema.json)
# Alone: it runs on the wall clock at 4x real time, and other tests taking the CPU would slow its control loop.
set_tests_properties(vemx_ros2_server PROPERTIES TIMEOUT 400 RUN_SERIAL TRUE)
add_test(NAME vemx_nav2_server
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ros2_backend/nav2_server_test.sh $<TARGET_FILE:vemx-server> $<TARGET_FILE:vemx> $<TARGET_FILE:vemx-sim>
          $<TARGET_FILE:cmd_vel_probe> $<TARGET_FILE:dds_graph> $<TARGET_FILE:resume_pub> ${PROJECT_SOURCE_DIR}/explorer/report.schema.json)
set_tests_properties(vemx_nav2_server PROPERTIES TIMEOUT 400 RUN_SERIAL TRUE)

# The ROS 2 messages' CDR against an independent serializer (Node's @foxglove/rosmsg2-serialization, pinned in
# ros2_backend/cdr_peer/package-lock.json and installed into the build tree once by the fixture), and bad
# input to a live Ros2Robot.
find_program(VEMX_NODE_EXECUTABLE node)
find_program(VEMX_NPM_EXECUTABLE npm)
add_executable(vemx_ros2_cdr_tests ros2_backend/cdr_peer_test.cpp ${PROJECT_SOURCE_DIR}/ros2_backend/src/cdr.cpp)
target_include_directories(vemx_ros2_cdr_tests PRIVATE ${PROJECT_SOURCE_DIR}/ros2_backend/src)
target_link_libraries(vemx_ros2_cdr_tests PRIVATE vemx_ros2_backend vemx_ros2_msgs Eigen3::Eigen nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(vemx_ros2_cdr_tests PRIVATE VEMX_NODE="${VEMX_NODE_EXECUTABLE}"
  VEMX_CDR_PEER_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/ros2_backend/cdr_peer.mjs" VEMX_CDR_PEER_DIR="${CMAKE_CURRENT_BINARY_DIR}/cdr_peer")
if(VEMX_NODE_EXECUTABLE AND VEMX_NPM_EXECUTABLE)
  add_test(NAME vemx_ros2_cdr_peer_setup COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ros2_backend/cdr_peer_setup.sh ${CMAKE_CURRENT_BINARY_DIR}/cdr_peer)
  set_tests_properties(vemx_ros2_cdr_peer_setup PROPERTIES FIXTURES_SETUP vemx_cdr_peer TIMEOUT 300)
  gtest_discover_tests(vemx_ros2_cdr_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60 FIXTURES_REQUIRED vemx_cdr_peer)
else()
  message(WARNING "node or npm not found: the CDR peer tests (vemx_ros2_cdr_tests) are not run")
endif()

add_executable(vemx_ros2_bad_input_tests ros2_backend/bad_input_test.cpp)
target_include_directories(vemx_ros2_bad_input_tests PRIVATE ${PROJECT_SOURCE_DIR}/ros2_backend/src)
target_link_libraries(vemx_ros2_bad_input_tests PRIVATE vemx_ros2_backend vemx_ros2_msgs Eigen3::Eigen spdlog::spdlog GTest::gtest_main)
gtest_discover_tests(vemx_ros2_bad_input_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60)
add_executable(vemx_ros2_sensor_stream_tests ros2_backend/sensor_streams_test.cpp)
target_include_directories(vemx_ros2_sensor_stream_tests PRIVATE ${PROJECT_SOURCE_DIR}/ros2_backend/src)
target_include_directories(vemx_ros2_sensor_stream_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(vemx_ros2_sensor_stream_tests PRIVATE vemx_ros2_backend vemx_ros2_msgs Eigen3::Eigen opencv_core opencv_imgcodecs GTest::gtest_main)
gtest_discover_tests(vemx_ros2_sensor_stream_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60)

# The server's named memories through the request handler, with real trials (PROTOCOL.md §5.7).
add_executable(vemx_memory_registry_tests server/memory_test.cpp)
target_link_libraries(vemx_memory_registry_tests PRIVATE vemx_server vemx_model_store GTest::gtest_main nlohmann_json::nlohmann_json)
gtest_discover_tests(vemx_memory_registry_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
# Storage faults: the server's SQLite behind a VFS that refuses writes on demand (its own process: it becomes the
# default VFS).
find_package(SQLite3 REQUIRED)
add_executable(vemx_storage_fault_tests server/storage_fault_test.cpp)
target_link_libraries(vemx_storage_fault_tests PRIVATE vemx_server vemx_model_store SQLite::SQLite3 GTest::gtest_main nlohmann_json::nlohmann_json)
gtest_discover_tests(vemx_storage_fault_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
add_test(NAME vemx_memory_server_cli
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/server/memory_cli_test.sh $<TARGET_FILE:vemx-server> $<TARGET_FILE:vemx> ${PROJECT_SOURCE_DIR}/python)
set_tests_properties(vemx_memory_server_cli PROPERTIES TIMEOUT 300)

# Fuzz targets (tests/fuzz/README.md), in a clang VEMX_SANITIZE build (build-fuzz/): libFuzzer, for the
# parsers and the request handler. Each runs VEMX_FUZZ_SECONDS (default 10) on its seed corpus here.
if(VEMX_SANITIZE)
  add_subdirectory(fuzz)
endif()

# MCAP recordings (mcap/): round trips, files cut short, corrupt bytes, files as other writers make them; and,
# in both directions, an independent implementation (Node's @mcap/core, @mcap/nodejs and @mcap/support, pinned
# in mcap/mcap_peer/package-lock.json and installed into the build tree once by the fixture): the McapPeer.*
# tests. The tests are named mcap.* (ctest -R mcap). liblz4 here writes the lz4 frames of the hand-built files.
pkg_check_modules(VEMX_TESTS_LZ4 REQUIRED IMPORTED_TARGET liblz4)
add_executable(vemx_mcap_tests mcap/mcap_test.cpp)
target_link_libraries(vemx_mcap_tests PRIVATE vemx_mcap PkgConfig::VEMX_TESTS_LZ4 OpenSSL::Crypto nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(vemx_mcap_tests PRIVATE VEMX_NODE="${VEMX_NODE_EXECUTABLE}"
  VEMX_MCAP_PEER_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/mcap/mcap_peer.mjs" VEMX_MCAP_PEER_DIR="${CMAKE_CURRENT_BINARY_DIR}/mcap_peer")
gtest_discover_tests(vemx_mcap_tests TEST_PREFIX "mcap." DISCOVERY_TIMEOUT 60 TEST_FILTER "-McapPeer.*" PROPERTIES TIMEOUT 120)
if(VEMX_NODE_EXECUTABLE AND VEMX_NPM_EXECUTABLE)
  add_test(NAME vemx_mcap_peer_setup COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mcap/mcap_peer_setup.sh ${CMAKE_CURRENT_BINARY_DIR}/mcap_peer)
  set_tests_properties(vemx_mcap_peer_setup PROPERTIES FIXTURES_SETUP vemx_mcap_peer TIMEOUT 300)
  gtest_discover_tests(vemx_mcap_tests TEST_PREFIX "mcap." DISCOVERY_TIMEOUT 60 TEST_FILTER "McapPeer.*" PROPERTIES TIMEOUT 120 FIXTURES_REQUIRED vemx_mcap_peer)
else()
  message(WARNING "node or npm not found: the MCAP peer tests (vemx_mcap_tests McapPeer.*) are not run")
endif()

# Trials recorded as MCAP (recording/): every topic at its rate, a recording cut short, the bag reader's
# refusals, vemx-memory eval on a recording against the trial's own SSIM, and the recording read by Foxglove's
# readers (@mcap/core for the file, @foxglove/rosmsg2-serialization for each message against its schema: the
# AnIndependentReader test, which needs both peers' packages).
add_executable(vemx_recording_tests recording/recording_test.cpp)
target_link_libraries(vemx_recording_tests PRIVATE vemx_recording vemx_sim_host vemx_model_store nlohmann_json::nlohmann_json GTest::gtest_main)
add_dependencies(vemx_recording_tests vemx-memory)
target_compile_definitions(vemx_recording_tests PRIVATE VEMX_SHIPPED_MODELS_DIR="${PROJECT_SOURCE_DIR}/model_store/defaults"
  VEMX_MEMORY_BIN="$<TARGET_FILE:vemx-memory>" VEMX_NODE="${VEMX_NODE_EXECUTABLE}"
  VEMX_RECORDING_PEER_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/recording/recording_peer.mjs"
  VEMX_MCAP_PEER_DIR="${CMAKE_CURRENT_BINARY_DIR}/mcap_peer" VEMX_CDR_PEER_DIR="${CMAKE_CURRENT_BINARY_DIR}/cdr_peer")
gtest_discover_tests(vemx_recording_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-*AnIndependentReader*" PROPERTIES TIMEOUT 300)
if(VEMX_NODE_EXECUTABLE AND VEMX_NPM_EXECUTABLE)
  gtest_discover_tests(vemx_recording_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "*AnIndependentReader*"
    PROPERTIES TIMEOUT 300 FIXTURES_REQUIRED "vemx_mcap_peer;vemx_cdr_peer")
endif()
