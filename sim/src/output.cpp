#include "hmd/sim/output.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "hmd/optics/error.hpp"

namespace hmd::sim {

void write_file_atomically(const std::string& path, const std::string& content) {
  const std::filesystem::path target(path);
  std::error_code ec;
  if (std::filesystem::is_directory(target, ec)) throw InputError(path + ": is a directory, not a file");
  const std::filesystem::path dir =
      target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  if (!std::filesystem::is_directory(dir, ec))
    throw InputError(path + ": the directory " + dir.string() + " does not exist");
  const std::string temp =
      (dir / ("." + target.filename().string() + ".tmp" + std::to_string(::getpid()))).string();
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path + ": cannot create a file in " + dir.string());
    out << content;
    out.flush();
    if (!out) {
      std::remove(temp.c_str());
      throw InputError(path + ": write failed (disk full?)");
    }
  }
  std::filesystem::rename(temp, target, ec);
  if (ec) {
    std::remove(temp.c_str());
    throw InputError(path + ": cannot rename the finished file into place: " + ec.message());
  }
}

}  // namespace hmd::sim
