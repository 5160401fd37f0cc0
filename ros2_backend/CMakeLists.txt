# The real robot over ROS 2 DDS topics (Cyclone DDS's C API): the only folder that includes DDS headers.
# The ROS 2 messages are IDL in idl/, written from the ROS 2 definitions, compiled by idlc into C structs
# as rmw_cyclonedds_cpp has them on the wire (pkg::msg::dds_::Name_, final, keyless, no type information).
enable_language(C)

set(VEMX_ROS2_IDL
  idl/builtin_interfaces.idl idl/std_msgs.idl idl/geometry_msgs.idl idl/sensor_msgs.idl idl/nav_msgs.idl
  idl/tf2_msgs.idl idl/rosgraph_msgs.idl idl/visualization_msgs.idl idl/unique_identifier_msgs.idl idl/rmw_request_header.idl
  idl/action_msgs.idl idl/nav2_msgs.idl)
idlc_generate(TARGET vemx_ros2_idl FILES ${VEMX_ROS2_IDL} INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}/idl
  DEFAULT_EXTENSIBILITY final NO_TYPE_INFO)

# The generated message types, compiled once.
add_library(vemx_ros2_msgs STATIC)
target_link_libraries(vemx_ros2_msgs PRIVATE vemx_ros2_idl PUBLIC CycloneDDS::ddsc)
target_include_directories(vemx_ros2_msgs PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
set_target_properties(vemx_ros2_msgs PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(vemx_ros2_backend
  src/dds.cpp
  src/messages.cpp
  src/tf_tree.cpp
  src/view_publisher.cpp
  src/ros2_robot.cpp
  src/emulator.cpp
  src/cdr_stream.cpp
  src/schemas.cpp
  src/recorder.cpp
  src/bag.cpp
  src/nav2_client.cpp
  src/nav2_server.cpp)
target_include_directories(vemx_ros2_backend PUBLIC include PRIVATE src)
target_link_libraries(vemx_ros2_backend
  PUBLIC vemx_robot vemx_fields vemx_common vemx_mcap
  PRIVATE vemx_ros2_msgs Eigen3::Eigen spdlog::spdlog opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(vemx_ros2_backend SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
