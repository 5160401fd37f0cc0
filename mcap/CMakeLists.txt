# MCAP recordings (https://mcap.dev/spec): a writer and a reader, written from the specification. Depends on
# nothing of vemx; zstd (chunk compression) and lz4 (reading and writing lz4 chunks) stay private.
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)

add_library(vemx_mcap src/writer.cpp src/reader.cpp)
target_include_directories(vemx_mcap PUBLIC include PRIVATE src)
target_link_libraries(vemx_mcap PRIVATE PkgConfig::ZSTD PkgConfig::LZ4)
