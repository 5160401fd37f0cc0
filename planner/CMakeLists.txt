# Occupancy mapping (OctoMap), frontier search, costmap, A*, path following and the exploration loop.
find_package(octomap REQUIRED)
add_library(vemx_planner
  src/occupancy_map.cpp
  src/costmap.cpp
  src/path_search.cpp
  src/frontier.cpp
  src/follower.cpp
  src/exploration.cpp
  src/curiosity.cpp)
target_include_directories(vemx_planner PUBLIC include)
target_include_directories(vemx_planner SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(vemx_planner PUBLIC vemx_common vemx_robot vemx_fields PRIVATE ${OCTOMAP_LIBRARIES} spdlog::spdlog)
