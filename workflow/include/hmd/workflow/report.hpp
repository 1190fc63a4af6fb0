// What a workflow step gives back: its result document (the step file's JSON) and the lines a
// person reads (the CLI prints them; Python hands them to a callback). Steps print nothing.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace hmd::workflow {

/// Receives a workflow's lines as they happen (a stage's name, a step's summary).
using Log = std::function<void(const std::string& line)>;

struct StepReport {
  nlohmann::json document;         ///< the step's result (its file when an output is given)
  std::vector<std::string> lines;  ///< the summary, one entry a line, no newlines
  /// Appends a printf-formatted line.
  void add(const char* format, ...) __attribute__((format(printf, 2, 3)));
  /// Writes `document` (2-space JSON, atomically) to `path` and appends "wrote PATH"; nothing when
  /// `path` is empty. The document's paths are first made relative to the file
  /// (core::record_paths_from_file), so that the folder can be moved.
  void write(const std::string& path);
};

/// Each of `report`'s lines to `log` (when set).
void forward(const StepReport& report, const Log& log);

}  // namespace hmd::workflow
