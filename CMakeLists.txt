cmake_minimum_required(VERSION 3.25)
project(vemx VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Warnings on for our own targets only (third-party headers are included as SYSTEM).
add_compile_options(-Wall -Wextra -Wpedantic -Wshadow $<$<COMPILE_LANGUAGE:CXX>:-Wnon-virtual-dtor>)

# VEMX_SANITIZE: AddressSanitizer and UndefinedBehaviorSanitizer on everything vemx builds. scripts/test
# builds the protocol, server, planner and explorer tests this way with GCC (build-sanitize/), and the
# libFuzzer targets of tests/fuzz with clang-14 (build-fuzz/), where the sources are also instrumented for
# libFuzzer.
# Boost 1.74's Asio looks for clang's coroutines only with libc++ (<experimental/coroutine>); clang 14 has
# C++20's with libstdc++ 12, which Asio then uses (its BOOST_ASIO_HAS_STD_COROUTINE test passes).
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  add_compile_definitions(BOOST_ASIO_HAS_CO_AWAIT=1)
endif()
option(VEMX_SANITIZE "build with ASan + UBSan (and, with clang, for libFuzzer)" OFF)
if(VEMX_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -O1 -g)
  add_link_options(-fsanitize=address,undefined)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fsanitize=fuzzer-no-link>)
  endif()
endif()

find_package(PkgConfig REQUIRED)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(nlohmann_json REQUIRED)
find_package(OpenSSL 3 REQUIRED)  # TLS of the server and its clients, SHA-256 of the model store
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(CycloneDDS REQUIRED)

enable_testing()
find_package(GTest REQUIRED)
include(GoogleTest)

add_subdirectory(common)
add_subdirectory(fields)
add_subdirectory(robot)
add_subdirectory(mcap)
add_subdirectory(sim_backend)
add_subdirectory(ros2_backend)
add_subdirectory(planner)
add_subdirectory(memory)
add_subdirectory(model_store)
add_subdirectory(explorer)
add_subdirectory(recording)
add_subdirectory(sim_host)
add_subdirectory(ros2_host)
add_subdirectory(proto)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(experiment)
add_subdirectory(apps)
add_subdirectory(bench)
add_subdirectory(tests)

include(packaging/packaging.cmake)
