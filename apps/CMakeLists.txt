# The executables: each folder holds one program's main() (vemx-memory's also vemx-train, which shares its
# footage and camera options). A program may bring libraries together where a library may not; nothing
# links a program. They are built into build/bin.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
add_subdirectory(vemx)
add_subdirectory(vemx-server)
add_subdirectory(vemx-explore)
add_subdirectory(vemx-sim)
add_subdirectory(vemx-memory)
