#include "vemx/common/token_file.hpp"

#include <cctype>
#include <fstream>

namespace vemx {

std::optional<std::string> read_token_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) return std::nullopt;
  std::string token;
  std::getline(in, token);
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) token.pop_back();
  return token;
}

}  // namespace vemx
