#include "hmd/core/error.hpp"

namespace hmd {
namespace {

std::string format_location(const SourceLocation& where, const std::string& message) {
  std::string out;
  if (!where.file.empty()) {
    out += where.file;
    if (where.line > 0) {
      // Appended piecewise: GCC 12's -Wrestrict misfires on chained operator+ here at -O3.
      out += ':';
      out += std::to_string(where.line);
      out += ':';
      out += std::to_string(where.column);
    }
    out += ": ";
  }
  if (!where.json_pointer.empty()) out += where.json_pointer + ": ";
  return out + message;
}

}  // namespace

InputError::InputError(const SourceLocation& where, const std::string& message)
    : std::runtime_error(format_location(where, message)), where_(where), message_(message) {}

}  // namespace hmd
