# The C++ client library and the vemx command line. Only the protocol below it: no server code.
find_package(Boost 1.74 REQUIRED)
add_library(vemx_client src/client.cpp)
target_include_directories(vemx_client PUBLIC include)
target_link_libraries(vemx_client PUBLIC vemx_proto nlohmann_json::nlohmann_json PRIVATE Boost::headers OpenSSL::SSL)
