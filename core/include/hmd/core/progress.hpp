// The one progress reporter of long jobs (rendering, datasets, captures, evaluations): on a
// terminal a live line redrawn in place at most 10 times a second, elsewhere (a log, a CI job) a
// line every 10 s and one at the end, nothing when quiet. Safe to call from several threads.
#pragma once

#include <chrono>
#include <cstdio>
#include <mutex>
#include <string>

namespace hmd::core {

/// "LABEL: DONE/TOTAL UNIT, RATE UNIT/s, ETA M:SS"; the rate (items a second) and the ETA are left
/// out while the rate is not yet known (0).
std::string progress_line(const std::string& label, const std::string& unit, int done, int total, double rate);

class Progress {
 public:
  enum class Mode { kQuiet, kTerminal, kLog };
  /// Mode::kTerminal when `out` is a terminal, else kLog; kQuiet when `quiet`.
  Progress(std::string label, std::string unit, bool quiet, std::FILE* out = stderr);
  Progress(std::string label, std::string unit, Mode mode, std::FILE* out);
  ~Progress();  ///< calls finish()
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// `done` of `total` items finished. The rate counts from the first update, so items done before
  /// the run (a resumed dataset) do not inflate it.
  void update(int done, int total);
  /// A free-form status instead of the count (an iteration's residual).
  void status(const std::string& text);
  /// Ends a live line on a terminal (after the last status()).
  void finish();

 private:
  void emit(const std::string& line, bool last);
  std::string label_, unit_;
  Mode mode_;
  std::FILE* out_;
  std::mutex mutex_;
  std::chrono::steady_clock::time_point start_, last_shown_;
  int first_done_ = -1;
  bool live_ = false;
};

}  // namespace hmd::core
