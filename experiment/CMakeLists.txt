# The paper's experiment over a vemx-server: trials of every condition on the same seeds, the summary with
# Fisher's exact test, and the figures. A client of the server, nothing more.
find_package(Boost 1.74 REQUIRED)
add_library(vemx_experiment src/experiment.cpp src/fisher.cpp src/outputs.cpp src/slurm.cpp)
target_include_directories(vemx_experiment PUBLIC include)
target_include_directories(vemx_experiment SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(vemx_experiment PUBLIC vemx_client nlohmann_json::nlohmann_json PRIVATE vemx_common Boost::headers opencv_core opencv_imgcodecs)
# The figures are drawn by matplotlib from the CSVs the library writes.
target_compile_definitions(vemx_experiment PRIVATE VEMX_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/plot_experiment.py")
