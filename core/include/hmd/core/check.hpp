// Checked assertions for internal invariants (not for user input, which raises InputError): active
// in every build type. A failure throws CheckFailure, which the CLI reports as an internal error.
#pragma once

#include <stdexcept>
#include <string>

namespace hmd::core {

/// A broken internal invariant. what() is "FILE:LINE: check failed: CONDITION (MESSAGE)".
class CheckFailure : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

[[noreturn]] void fail_check(const char* file, int line, const char* condition, const std::string& message);

}  // namespace hmd::core

/// Throws hmd::core::CheckFailure naming the file, line and condition when `condition` is false.
#define HMD_CHECK(condition, message) \
  ((condition) ? static_cast<void>(0) : ::hmd::core::fail_check(__FILE__, __LINE__, #condition, (message)))
