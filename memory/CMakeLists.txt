# Episodic memory: SSIM, clips, the NoveltyModel interface and its registry, the ConvLSTM autoencoder, the paper
# code's own network and the VAE baseline. The only folder that sees LibTorch, and only in its torch_common.cpp and *_model.cpp files:
# each of those takes ~18 s and 1.1 GB to compile.
find_package(Torch REQUIRED)
# oneDNN (libdnnl-dev), the one torch itself links, for its sgemm in the ConvLSTM's recurrence (src/kernels.cpp).
# Its CMake package would pull in OpenCL, so the library and header are found directly.
find_library(DNNL_LIBRARY NAMES dnnl REQUIRED)
find_path(DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.h REQUIRED)
add_library(vemx_memory
  src/ssim.cpp
  src/clip_buffer.cpp
  src/episodic_memory.cpp
  src/novelty_model.cpp
  src/torch_common.cpp
  src/kernels.cpp
  src/convlstm_model.cpp
  src/convlstm_code_model.cpp
  src/vae_model.cpp
  src/checkpoint.cpp
  src/novelty_threshold.cpp
  src/novelty_score.cpp)
target_include_directories(vemx_memory PUBLIC include)
# The hand-written kernels' clamps, selects and square roots vectorise only when float operations may not
# trap nor set errno; nothing in vemx reads floating-point exception flags or errno after arithmetic.
set_source_files_properties(src/kernels.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-fno-math-errno")
target_link_libraries(vemx_memory PUBLIC vemx_common vemx_robot vemx_fields nlohmann_json::nlohmann_json PRIVATE ${TORCH_LIBRARIES} ${DNNL_LIBRARY})
# clang (the sanitizer and fuzzing build) cannot compile LibTorch 1.13's headers as C++20 against libstdc++ 12
# (a std::vector of the then incomplete c10::IValue in a constexpr destructor): the files that include them
# are C++17 there, and the headers they share with the rest stay C++17-clean.
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  set_source_files_properties(src/torch_common.cpp src/convlstm_model.cpp src/convlstm_code_model.cpp src/vae_model.cpp PROPERTIES COMPILE_OPTIONS "-std=gnu++17;-Wno-c++20-extensions")
endif()
# Torch's headers are not warning-clean: keep our warnings for our code only.
target_include_directories(vemx_memory SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS} ${DNNL_INCLUDE_DIR})
