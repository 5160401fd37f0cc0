# The wire protocol: vemx.proto compiled by protoc, and the length-prefixed frame codec.
find_package(Protobuf REQUIRED)
protobuf_generate_cpp(VEMX_PROTO_SRCS VEMX_PROTO_HDRS vemx.proto)
add_library(vemx_proto src/frame.cpp ${VEMX_PROTO_SRCS})
target_include_directories(vemx_proto PUBLIC include ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(vemx_proto PUBLIC protobuf::libprotobuf)
# Generated code is not ours to warn about.
set_source_files_properties(${VEMX_PROTO_SRCS} PROPERTIES COMPILE_OPTIONS "-Wno-pedantic;-Wno-shadow;-Wno-unused-parameter")

# The Python module of the same .proto, for the protocol tests and the check that python/vemx/vemx_pb2.py matches it.
set(VEMX_PROTO_PYTHON_DIR ${CMAKE_CURRENT_BINARY_DIR}/python CACHE INTERNAL "vemx_pb2.py lives here")
add_custom_command(
  OUTPUT ${VEMX_PROTO_PYTHON_DIR}/vemx_pb2.py
  COMMAND ${CMAKE_COMMAND} -E make_directory ${VEMX_PROTO_PYTHON_DIR}
  COMMAND protobuf::protoc --python_out=${VEMX_PROTO_PYTHON_DIR} -I ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/vemx.proto
  DEPENDS vemx.proto
  COMMENT "Generating vemx_pb2.py")
add_custom_target(vemx_proto_python ALL DEPENDS ${VEMX_PROTO_PYTHON_DIR}/vemx_pb2.py)
