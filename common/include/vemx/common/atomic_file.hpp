#pragma once
// Files a reader must never see half-written (reports, checkpoints, summaries).

#include <filesystem>
#include <string_view>

namespace vemx {

/// Writes `bytes` to PATH.tmp, flushes it, then renames it over `path` (atomic on one file system), so a
/// reader sees the old file or the new one, never a part. Throws std::runtime_error naming the file.
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes);

}  // namespace vemx
