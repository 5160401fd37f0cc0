# Checkpoints: content-addressed files, manifests and an SQLite index with tags.
find_package(SQLite3 REQUIRED)
add_library(vemx_store src/sha256.cpp src/store.cpp)
target_include_directories(vemx_store PUBLIC include)
target_link_libraries(vemx_store PUBLIC nlohmann_json::nlohmann_json PRIVATE vemx_common OpenSSL::Crypto SQLite::SQLite3)
