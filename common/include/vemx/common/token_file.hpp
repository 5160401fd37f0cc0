#pragma once
// The token file vemx-server's token_file and the clients' --token-file share: its first line is the token.

#include <filesystem>
#include <optional>
#include <string>

namespace vemx {

/// The file's first line without trailing whitespace (a newline, a CR); none when the file cannot be read.
std::optional<std::string> read_token_file(const std::filesystem::path& file);

}  // namespace vemx
