// Output files are written atomically: to a temporary name beside the target, then renamed, so a
// crash or an error never leaves a half-written file under the real name.
#pragma once

#include <string>

namespace hmd::sim {

/// Writes `content` to `path` atomically; throws hmd::InputError naming the path when it cannot.
void write_file_atomically(const std::string& path, const std::string& content);

}  // namespace hmd::sim
