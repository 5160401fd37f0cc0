# vemx-explore runs one trial in-process on the simulated robot. The library above never sees the
# simulator: this executable brings the two together through vemx_sim_host, as the server does (and
# vemx_recording for --record).
add_executable(vemx-explore vemx_explore.cpp)
target_link_libraries(vemx-explore PRIVATE vemx_explorer vemx_sim_host vemx_recording vemx_model_store vemx_tool spdlog::spdlog)
target_compile_definitions(vemx-explore PRIVATE VEMX_SHIPPED_MODELS_DIR="${PROJECT_SOURCE_DIR}/model_store/defaults")
