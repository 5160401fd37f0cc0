# Checkpoints: content-addressed files, manifests and an SQLite index with tags.
find_package(SQLite3 REQUIRED)
add_library(vemx_model_store src/sha256.cpp src/store.cpp)
target_include_directories(vemx_model_store PUBLIC include)
target_link_libraries(vemx_model_store PUBLIC nlohmann_json::nlohmann_json PRIVATE vemx_common OpenSSL::Crypto SQLite::SQLite3)
