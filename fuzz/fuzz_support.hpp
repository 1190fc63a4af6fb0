// What every fuzz target shares (docs/reliability.md). A target writes libFuzzer's bytes to a file
// of the name its reader expects, calls the reader, and accepts hmd::InputError, the documented
// refusal of bad input, as the only way to fail: a crash, a sanitizer report, a hang, a leak or any
// other exception is a finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <string_view>

#include "hmd/core/error.hpp"

namespace hmd::fuzz {

/// This process's folder under $TMPDIR (made once). Its `scenes/` holds links to the bundled scenes'
/// entries and `assets/` links to the bundled assets, so that the relative references of a seed (a scene's "eyes/navarro1985.json",
/// "../assets/eyelids.gltf") resolve as they do in the bundled files.
const std::string& work_dir();

/// Writes the bytes to work_dir()/relative (folders made as needed) and returns the file's path.
std::string write_input(const std::string& relative, std::string_view bytes);

/// The bytes as a string view.
inline std::string_view bytes(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// The input split at the first line that is exactly "----" (for targets that read two files);
/// the second part is empty when there is no such line.
std::pair<std::string_view, std::string_view> split_input(std::string_view input);

/// Runs `read`; an InputError is the reader's refusal and ends the run normally. Any other exception
/// is printed and aborts, so libFuzzer records the input as a crash.
template <class Read>
int run(Read&& read) {
  try {
    read();
  } catch (const InputError&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hmd fuzz: an exception that is not an InputError escaped: %s\n", e.what());
    std::abort();
  }
  return 0;
}

}  // namespace hmd::fuzz
