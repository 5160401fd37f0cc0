# Simulated robot and worlds: Bullet collisions and laser, EGL camera, scripted actors.
file(GLOB VEMX_WORLD_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/worlds/*.yaml)
set(VEMX_SHIPPED_WORLDS_CPP ${CMAKE_CURRENT_BINARY_DIR}/shipped_worlds.cpp)
add_custom_command(
  OUTPUT ${VEMX_SHIPPED_WORLDS_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${VEMX_SHIPPED_WORLDS_CPP} -DWORLDS_DIR=${CMAKE_CURRENT_SOURCE_DIR}/worlds
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_worlds.cmake
  DEPENDS ${VEMX_WORLD_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_worlds.cmake
  COMMENT "Embedding shipped worlds")

add_library(vemx_sim_backend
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
target_include_directories(vemx_sim_backend PUBLIC include PRIVATE src)
target_link_libraries(vemx_sim_backend
  PUBLIC vemx_common vemx_robot
  PRIVATE yaml-cpp spdlog::spdlog PkgConfig::BULLET OpenGL::OpenGL OpenGL::EGL)
