# The simulator as a robot host (explorer::RobotHost) for vemx-server and vemx-explore. The explorer never
# sees the simulator; this library brings the two together.
add_library(vemx_sim_host src/sim_host.cpp)
target_include_directories(vemx_sim_host PUBLIC include)
target_link_libraries(vemx_sim_host PUBLIC vemx_explorer vemx_sim_backend)
