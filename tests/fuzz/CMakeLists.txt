# Fuzz targets. With clang (build-fuzz/): libFuzzer, coverage-guided, for the parsers that need no LibTorch.
# With GCC (build-sanitize/): the request handler's target, which needs the whole server and so LibTorch,
# whose 1.13 headers clang cannot compile as C++20, under mutation_driver.cpp (random mutations of the seed
# corpus, no coverage feedback), with ASan and UBSan.
set(run ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh)
function(vemx_fuzz_test target)
  add_test(NAME vemx_fuzz_${target}
    COMMAND ${run} $<TARGET_FILE:vemx_fuzz_${target}> ${target} ${VEMX_PROTO_PYTHON_DIR} ${PROJECT_SOURCE_DIR} $ENV{VEMX_FUZZ_SECONDS})
  set_tests_properties(vemx_fuzz_${target} PROPERTIES LABELS sanitize TIMEOUT 900)
endfunction()

if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  foreach(target frame_decoder map_rle world_file rooms_file manifest)
    add_executable(vemx_fuzz_${target} fuzz_${target}.cpp)
    target_link_options(vemx_fuzz_${target} PRIVATE -fsanitize=fuzzer)
    vemx_fuzz_test(${target})
  endforeach()
  target_link_libraries(vemx_fuzz_frame_decoder PRIVATE vemx_proto)
  target_link_libraries(vemx_fuzz_map_rle PRIVATE vemx_proto)
  target_link_libraries(vemx_fuzz_world_file PRIVATE vemx_sim)
  # The parser alone: the explorer library links the episodic memory (LibTorch).
  target_sources(vemx_fuzz_rooms_file PRIVATE ${PROJECT_SOURCE_DIR}/explorer/src/rooms_file.cpp)
  target_include_directories(vemx_fuzz_rooms_file PRIVATE ${PROJECT_SOURCE_DIR}/explorer/include)
  target_link_libraries(vemx_fuzz_rooms_file PRIVATE vemx_common vemx_planner yaml-cpp)
  target_link_libraries(vemx_fuzz_manifest PRIVATE vemx_store nlohmann_json::nlohmann_json)
else()
  add_executable(vemx_fuzz_request_handler fuzz_request_handler.cpp mutation_driver.cpp)
  target_link_libraries(vemx_fuzz_request_handler PRIVATE vemx_server vemx_proto spdlog::spdlog)
  vemx_fuzz_test(request_handler)
endif()
