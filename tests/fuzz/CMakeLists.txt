# libFuzzer targets (clang, in a VEMX_SANITIZE build: coverage-guided, with ASan and UBSan): the parsers, and
# the request handler against a live server state (which needs the whole server and so LibTorch: clang
# compiles memory's LibTorch files as C++17, memory/CMakeLists.txt).
set(run ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh)
function(vemx_fuzz_test target)
  add_test(NAME vemx_fuzz_${target}
    COMMAND ${run} $<TARGET_FILE:vemx_fuzz_${target}> ${target} ${VEMX_PROTO_PYTHON_DIR} ${PROJECT_SOURCE_DIR} $ENV{VEMX_FUZZ_SECONDS})
  set_tests_properties(vemx_fuzz_${target} PROPERTIES LABELS sanitize TIMEOUT 900)
endfunction()

if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  foreach(target frame_decoder map_rle world_file rooms_file manifest request_handler)
    add_executable(vemx_fuzz_${target} fuzz_${target}.cpp)
    target_link_options(vemx_fuzz_${target} PRIVATE -fsanitize=fuzzer)
    vemx_fuzz_test(${target})
  endforeach()
  target_link_libraries(vemx_fuzz_frame_decoder PRIVATE vemx_proto)
  target_link_libraries(vemx_fuzz_map_rle PRIVATE vemx_proto)
  target_link_libraries(vemx_fuzz_world_file PRIVATE vemx_sim_backend)
  # The parser alone: the explorer library links the episodic memory (LibTorch).
  target_sources(vemx_fuzz_rooms_file PRIVATE ${PROJECT_SOURCE_DIR}/explorer/src/rooms_file.cpp)
  target_include_directories(vemx_fuzz_rooms_file PRIVATE ${PROJECT_SOURCE_DIR}/explorer/include)
  target_link_libraries(vemx_fuzz_rooms_file PRIVATE vemx_common vemx_planner yaml-cpp)
  target_link_libraries(vemx_fuzz_manifest PRIVATE vemx_model_store nlohmann_json::nlohmann_json)
  target_link_libraries(vemx_fuzz_request_handler PRIVATE vemx_server vemx_proto spdlog::spdlog)
endif()
