#include "hmd/core/check.hpp"

namespace hmd::core {

void fail_check(const char* file, int line, const char* condition, const std::string& message) {
  throw CheckFailure(std::string(file) + ":" + std::to_string(line) + ": check failed: " + condition + " (" +
                     message + ")");
}

}  // namespace hmd::core
