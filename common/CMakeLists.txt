# What every library and tool shares: typed failures and require(), the atomic file write, the UTC clock, where
# the shipped data is, and the tools' error-to-exit-code scaffolding. The bottom of the dependency graph: it
# depends on nothing of vemx.
add_library(vemx_common src/errors.cpp src/atomic_file.cpp src/clock.cpp src/token_file.cpp src/shipped_data.cpp)
target_include_directories(vemx_common PUBLIC include)

# The command-line tools' main() scaffolding (CLI11 is header-only; only tools link this).
add_library(vemx_tool src/tool.cpp)
target_link_libraries(vemx_tool PUBLIC vemx_common CLI11::CLI11)
# --version prints the project version of the top-level CMakeLists.txt.
target_compile_definitions(vemx_tool PRIVATE VEMX_VERSION="${PROJECT_VERSION}")
