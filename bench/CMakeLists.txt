# Benchmarks: they print machine-readable figures; nothing here is asserted by a test.
add_executable(vemx-bench-protocol protocol_bench.cpp)
target_link_libraries(vemx-bench-protocol PRIVATE vemx_server vemx_client CLI11::CLI11 nlohmann_json::nlohmann_json)
