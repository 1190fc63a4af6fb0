// Shared test helpers: bundled file paths and temporary files.
#pragma once

#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>

#include "hmd/core/error.hpp"

namespace hmd::test {

/// The InputError message that `f` throws, or "" when it throws none.
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

inline std::string source_path(const std::string& relative) {
  return std::string(HMDSIM_SOURCE_DIR) + "/" + relative;
}

/// A directory private to this test process: ctest runs test cases as parallel processes, so fixed
/// names directly under the shared temporary directory would race.
inline std::string private_temp_dir() {
  static const std::string dir = [] {
    const std::filesystem::path path =
        std::filesystem::path(::testing::TempDir()) / ("hmdsim-test-" + std::to_string(::getpid()));
    std::filesystem::create_directories(path);
    return path.string() + "/";
  }();
  return dir;
}

/// Writes `text` to a fresh file in this process's temporary directory and returns its path.
inline std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = private_temp_dir() + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

/// Expects every part in `message` (an error message), naming what was missing.
inline void expect_contains_all(const std::string& message, std::initializer_list<const char*> parts) {
  for (const char* part : parts)
    EXPECT_NE(message.find(part), std::string::npos) << "got: \"" << message << "\" want: " << part;
}

}  // namespace hmd::test
