# The Robot interface and its value types: no dependencies beyond the standard library.
add_library(vemx_robot src/types.cpp src/navigator.cpp)
target_include_directories(vemx_robot PUBLIC include)
