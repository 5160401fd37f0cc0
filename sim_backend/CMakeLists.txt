# Simulated robot and worlds: Bullet collisions and laser, EGL camera, scripted actors.
file(GLOB VEMX_WORLD_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/worlds/*.yaml)
set(VEMX_SHIPPED_WORLDS_CPP ${CMAKE_CURRENT_BINARY_DIR}/shipped_worlds.cpp)
add_custom_command(
  OUTPUT ${VEMX_SHIPPED_WORLDS_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${VEMX_SHIPPED_WORLDS_CPP} -DWORLDS_DIR=${CMAKE_CURRENT_SOURCE_DIR}/worlds
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_worlds.cmake
  DEPENDS ${VEMX_WORLD_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_worlds.cmake
  COMMENT "Embedding shipped worlds")

add_library(vemx_sim
  src/world.cpp
  src/scene.cpp
  src/textures.cpp
  src/physics.cpp
  src/renderer.cpp
  src/actor_motion.cpp
  src/sim_robot.cpp
  src/wander.cpp
  src/drive.cpp
  ${VEMX_SHIPPED_WORLDS_CPP})
target_include_directories(vemx_sim PUBLIC include PRIVATE src)
target_link_libraries(vemx_sim
  PUBLIC vemx_common vemx_robot
  PRIVATE yaml-cpp spdlog::spdlog PkgConfig::BULLET OpenGL::OpenGL OpenGL::EGL)

# Tools a person uses to look at worlds: render, map, drive, bench; ros2 (a TurtleBot3 on DDS) and rooms.
add_executable(vemx-sim tools/vemx_sim.cpp tools/drawing.cpp)
# ros2 and rooms compose the simulator with the ROS 2 emulator and the rooms file: a tool may link across.
target_link_libraries(vemx-sim PRIVATE vemx_sim vemx_sim_trial vemx_ros2 vemx_explorer vemx_tool spdlog::spdlog nlohmann_json::nlohmann_json
  opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(vemx-sim SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
