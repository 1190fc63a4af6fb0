// The project's one error type for bad user input (files, flags, images, non-physical values).
// Broken internal invariants are assertions, not InputErrors.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>

namespace hmd {

/// Where in a user file a bad value sits. Empty fields are omitted from the message.
struct SourceLocation {
  std::string file;          ///< path as the user gave it
  int line = 0;              ///< 1-based; 0 = unknown
  int column = 0;            ///< 1-based; 0 = unknown
  std::string json_pointer;  ///< RFC 6901 pointer of the field, e.g. "/surfaces/2/radius_mm"
};

/// Bad input. what() is one line: "file:line:column: /pointer: message".
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message), message_(message) {}
  InputError(const SourceLocation& where, const std::string& message);

  const SourceLocation& where() const { return where_; }
  /// The rule that was broken, without the location prefix.
  const std::string& message() const { return message_; }

 private:
  SourceLocation where_;
  std::string message_;
};

/// Bad input in a library call's parameter: what() is "parameter: reason". A front end that knows
/// the parameter by another name (the CLI's `--views` for `views`) reports it under that name.
class ParameterError : public InputError {
 public:
  ParameterError(std::string parameter, std::string reason)
      : InputError(parameter + ": " + reason), parameter_(std::move(parameter)), reason_(std::move(reason)) {}
  const std::string& parameter() const { return parameter_; }  ///< e.g. "views", "distances_mm"
  const std::string& reason() const { return reason_; }

 private:
  std::string parameter_, reason_;
};

}  // namespace hmd
