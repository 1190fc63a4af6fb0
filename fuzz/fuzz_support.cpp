#include "fuzz_support.hpp"

#include <filesystem>
#include <fstream>

#include <unistd.h>

namespace hmd::fuzz {
namespace fs = std::filesystem;

const std::string& work_dir() {
  static const std::string dir = [] {
    const fs::path d = fs::temp_directory_path() / ("hmdsim-fuzz-" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    // scenes/ is a real folder (the inputs are written into it) of links to the bundled entries.
    fs::create_directories(d / "scenes");
    for (const fs::directory_entry& e : fs::directory_iterator(fs::path(HMDSIM_SOURCE_DIR) / "scenes"))
      fs::create_symlink(e.path(), d / "scenes" / e.path().filename());
    fs::create_directory_symlink(fs::path(HMDSIM_SOURCE_DIR) / "assets", d / "assets");
    fs::create_directories(d / "in");
    return d.string();
  }();
  return dir;
}

std::string write_input(const std::string& relative, std::string_view bytes) {
  const fs::path path = fs::path(work_dir()) / relative;
  fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) {
    std::fprintf(stderr, "hmd fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
  return path.string();
}

std::pair<std::string_view, std::string_view> split_input(std::string_view input) {
  constexpr std::string_view kSeparator = "\n----\n";
  if (input.starts_with("----\n")) return {std::string_view(), input.substr(5)};
  const std::size_t at = input.find(kSeparator);
  if (at == std::string_view::npos) return {input, std::string_view()};
  return {input.substr(0, at + 1), input.substr(at + kSeparator.size())};
}

}  // namespace hmd::fuzz
