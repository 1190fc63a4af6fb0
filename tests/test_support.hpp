// Shared test helpers: bundled file paths and temporary files.
#pragma once

#include <fstream>
#include <initializer_list>
#include <string>

#include <gtest/gtest.h>

namespace hmd::test {

inline std::string source_path(const std::string& relative) {
  return std::string(HMDSIM_SOURCE_DIR) + "/" + relative;
}

/// Writes `text` to a fresh file in the test's temporary directory and returns its path.
inline std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

/// Expects every part in `message` (an error message), naming what was missing.
inline void expect_contains_all(const std::string& message, std::initializer_list<const char*> parts) {
  for (const char* part : parts)
    EXPECT_NE(message.find(part), std::string::npos) << "got: \"" << message << "\" want: " << part;
}

}  // namespace hmd::test
