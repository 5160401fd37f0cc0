# The simulator as a robot host (explorer::RobotHost) for vemx-server and vemx-explore. The explorer never
# sees the simulator; this library brings the two together.
add_library(vemx_sim_trial src/sim_trial.cpp)
target_include_directories(vemx_sim_trial PUBLIC include)
target_link_libraries(vemx_sim_trial PUBLIC vemx_explorer vemx_sim)
