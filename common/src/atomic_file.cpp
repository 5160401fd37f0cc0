#include "vemx/common/atomic_file.hpp"

#include <fstream>
#include <stdexcept>
#include <system_error>

namespace vemx {

void write_file_atomically(const std::filesystem::path& path, std::string_view bytes) {
  const std::filesystem::path temporary = path.string() + ".tmp";
  std::error_code ec;
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + temporary.string());
    out.write(bytes.data(), std::streamsize(bytes.size()));
    if (!out.flush()) {  // a full disk, a file size limit: nothing half-written stays behind
      out.close();
      std::filesystem::remove(temporary, ec);
      throw std::runtime_error("cannot write " + temporary.string() + " (" + std::to_string(bytes.size()) + " bytes)");
    }
  }
  std::filesystem::rename(temporary, path, ec);
  if (ec) {
    std::filesystem::remove(temporary, ec);
    throw std::runtime_error("cannot write " + path.string() + ": " + ec.message());
  }
}

}  // namespace vemx
