#include "hmd/core/output.hpp"

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <random>
#include <sstream>

#include "hmd/core/error.hpp"

namespace hmd::core {

std::string unique_suffix() {
  static std::random_device device;
  const std::uint64_t r = (static_cast<std::uint64_t>(device()) << 32) ^ device();
  char suffix[24];
  std::snprintf(suffix, sizeof suffix, "-%016llx", static_cast<unsigned long long>(r));
  return suffix;
}

AtomicFile::AtomicFile(const std::string& path) : path_(path) {
  const std::filesystem::path target(path);
  std::error_code ec;
  if (std::filesystem::is_directory(target, ec)) throw InputError(path + ": is a directory, not a file");
  const std::filesystem::path dir =
      target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  if (!std::filesystem::is_directory(dir, ec))
    throw InputError(path + ": the directory " + dir.string() + " does not exist");
  temp_ = (dir / ("." + target.filename().string() + ".tmp" + unique_suffix())).string();
  out_.open(temp_, std::ios::binary | std::ios::trunc);
  if (!out_) throw InputError(path + ": cannot create a file in " + dir.string());
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    out_.close();
    std::remove(temp_.c_str());
  }
}

void AtomicFile::commit() {
  out_.flush();
  out_.close();
  if (!out_) throw InputError(path_ + ": write failed (disk full?)");
  std::error_code ec;
  std::filesystem::rename(temp_, path_, ec);
  if (ec) throw InputError(path_ + ": cannot rename the finished file into place: " + ec.message());
  committed_ = true;
}

void write_file_atomically(const std::string& path, const std::string& content) {
  AtomicFile file(path);
  file.stream() << content;
  file.commit();
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw InputError(path + ": cannot read");
  return s.str();
}

}  // namespace hmd::core
