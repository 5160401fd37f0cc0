#include "vemx/common/shipped_data.hpp"

#include <system_error>

namespace vemx {

std::filesystem::path shipped_data(const std::string& name, const std::filesystem::path& in_source_tree) {
  std::error_code ec;
  const std::filesystem::path program = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::filesystem::path installed = program.parent_path().parent_path() / "share" / "vemx" / name;
    if (std::filesystem::exists(installed, ec)) return installed;
  }
  return in_source_tree;
}

}  // namespace vemx
