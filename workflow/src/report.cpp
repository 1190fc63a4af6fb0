#include "hmd/workflow/report.hpp"

#include <cstdarg>
#include <cstdio>

#include "hmd/core/output.hpp"

namespace hmd::workflow {

void StepReport::add(const char* format, ...) {
  std::va_list args, copy;
  va_start(args, format);
  va_copy(copy, args);
  const int n = std::vsnprintf(nullptr, 0, format, copy);
  va_end(copy);
  std::string text(static_cast<size_t>(n > 0 ? n : 0), '\0');
  if (n > 0) std::vsnprintf(text.data(), text.size() + 1, format, args);
  va_end(args);
  lines.push_back(std::move(text));
}

void StepReport::write(const std::string& path) {
  if (path.empty()) return;
  core::record_paths_from_file(document, path);
  core::write_file_atomically(path, document.dump(2) + "\n");
  lines.push_back("wrote " + path);
}

void forward(const StepReport& report, const Log& log) {
  if (!log) return;
  for (const std::string& line : report.lines) log(line);
}

}  // namespace hmd::workflow
