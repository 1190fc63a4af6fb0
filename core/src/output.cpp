#include "hmd/core/output.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <random>
#include <sstream>

#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"

namespace hmd::core {

std::string unique_suffix() {
  static std::random_device device;
  const std::uint64_t r = (static_cast<std::uint64_t>(device()) << 32) ^ device();
  char suffix[24];
  std::snprintf(suffix, sizeof suffix, "-%016llx", static_cast<unsigned long long>(r));
  return suffix;
}

void create_output_directory(const std::string& dir, const std::string& for_file) {
  const std::string who = for_file.empty() ? dir : for_file;
  std::error_code ec;
  if (std::filesystem::is_directory(dir, ec)) return;
  if (std::filesystem::exists(dir, ec))
    throw InputError(who + ": " + dir + " exists and is not a directory");
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(who + ": cannot create the directory " + dir + ": " + ec.message());
}

AtomicFile::AtomicFile(const std::string& path) : path_(path == "-" ? "/dev/stdout" : path) {
  namespace fs = std::filesystem;
  const fs::path target(path_);
  std::error_code ec;
  const fs::file_status status = fs::status(target, ec);
  if (fs::is_directory(status)) throw InputError(path + ": is a directory, not a file");
  if (fs::exists(status) && !fs::is_regular_file(status)) {
    // A device or a pipe (/dev/null, /dev/stdout, a FIFO) is written to as it is: renaming a
    // temporary over it would replace the device with a file. Anything else is refused.
    if (!fs::is_character_file(status) && !fs::is_fifo(status))
      throw InputError(path + ": not a regular file, a character device or a pipe; give a file name");
    out_.open(path_, std::ios::binary);
    if (!out_) throw InputError(path + ": cannot open for writing");
    return;
  }
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  create_output_directory(dir.string(), path);
  // ".NAME.tmp-<16 hex>" stays within the 255 bytes a name may have: a long NAME is shortened.
  const std::string suffix = ".tmp" + unique_suffix();
  const std::string name = target.filename().string();
  temp_ = (dir / ("." + name.substr(0, std::min(name.size(), 254 - suffix.size())) + suffix)).string();
  out_.open(temp_, std::ios::binary | std::ios::trunc);
  if (!out_) throw InputError(path + ": cannot create a file in " + dir.string());
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    out_.close();
    if (!temp_.empty()) std::remove(temp_.c_str());
  }
}

void AtomicFile::commit() {
  out_.flush();
  const bool flushed = static_cast<bool>(out_);
  const int error = errno;
  out_.close();
  if (!flushed || !out_)
    throw InputError(path_ + ": write failed" + (error == ENOSPC ? std::string(": the disk is full") : std::string(" (disk full?)")));
  if (temp_.empty()) {  // written in place (a device or a pipe)
    committed_ = true;
    return;
  }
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

std::string path_from_file(const std::string& path, const std::string& recording_file) {
  if (path.empty()) return path;
  namespace fs = std::filesystem;
  const fs::path folder = fs::absolute(recording_file).lexically_normal().parent_path();
  const fs::path relative = fs::absolute(path).lexically_normal().lexically_relative(folder);
  return relative.empty() ? fs::absolute(path).lexically_normal().string() : relative.string();
}

std::string resolve_from_file(const std::string& recorded, const std::string& recording_file) {
  namespace fs = std::filesystem;
  if (recorded.empty() || fs::path(recorded).is_absolute()) return recorded;
  return (fs::path(recording_file).parent_path() / recorded).lexically_normal().string();
}

void record_paths_from_file(nlohmann::json& doc, const std::string& recording_file) {
  if (doc.is_array())
    for (nlohmann::json& v : doc) record_paths_from_file(v, recording_file);
  if (!doc.is_object()) return;
  for (auto& [key, value] : doc.items()) {
    static const char* const kPathKeys[] = {"file",    "image",   "cloud", "output",     "captures",           "manifest",
                                            "headset", "nominal", "truth", "calibrated", "calibrated_headset", "lut"};
    const bool named = std::find(std::begin(kPathKeys), std::end(kPathKeys), key) != std::end(kPathKeys) ||
                       (key.size() > 5 && key.compare(key.size() - 5, 5, "_file") == 0);
    if (named && value.is_string())
      value = path_from_file(value.get<std::string>(), recording_file);
    else
      record_paths_from_file(value, recording_file);
  }
}

void require_regular_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) return;  // the caller's own "cannot read" names what was wanted
  if (fs::is_directory(status)) throw InputError(path + ": cannot read: a directory, not a file");
  if (!fs::is_regular_file(status))
    throw InputError(path + ": cannot read: not a regular file (a device, pipe or socket); hmdsim reads files only");
}

namespace {
std::atomic<bool> outside_references{false};
}  // namespace

void allow_outside_references(bool allowed) { outside_references = allowed; }

std::string outside_folder_reason(const std::string& referenced, const std::string& referencing_file) {
  if (outside_references) return {};
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path folder = fs::weakly_canonical(fs::absolute(referencing_file).parent_path(), ec);
  const fs::path target = ec ? fs::path() : fs::weakly_canonical(fs::absolute(referenced), ec);
  const fs::path inside = ec ? fs::path() : target.lexically_relative(folder);
  if (!ec && !inside.empty() && *inside.begin() != ".." && inside != ".") return {};
  return quoted(referenced) + " lies outside " + quoted(folder.string()) +
         ", the folder of the file that names it (hmdsim --allow-outside-refs allows that)";
}

std::string resolved_path(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path absolute = fs::absolute(path, ec);
  if (ec) absolute = path;
  const fs::path resolved = fs::weakly_canonical(absolute, ec);
  return (ec ? absolute.lexically_normal() : resolved).string();
}

std::string read_file(const std::string& path) {
  require_regular_file(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw InputError(path + ": cannot read");
  return s.str();
}

}  // namespace hmd::core
