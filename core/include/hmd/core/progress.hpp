// The one progress reporter of long jobs (rendering, datasets, captures, evaluations): on a
// terminal a live line redrawn in place at most 10 times a second, elsewhere (a log, a CI job) a
// line every 10 s, also while no item finishes (a heartbeat), and one at the end; nothing when
// quiet. Safe to call from several threads.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>

namespace hmd::core {

/// "LABEL: DONE/TOTAL UNIT, RATE UNIT/s, ETA M:SS"; the rate (items a second) and the ETA are left
/// out while the rate is not yet known (0). With `elapsed_s` ≥ 0, ", M:SS elapsed" after it.
std::string progress_line(const std::string& label, const std::string& unit, int done, int total, double rate,
                          double elapsed_s = -1.0);

class Progress {
 public:
  enum class Mode { kQuiet, kTerminal, kLog };
  /// Mode::kTerminal when `out` is a terminal, else kLog; kQuiet when `quiet`.
  Progress(std::string label, std::string unit, bool quiet, std::FILE* out = stderr);
  /// `log_period_s`: the seconds between lines in Mode::kLog.
  Progress(std::string label, std::string unit, Mode mode, std::FILE* out, double log_period_s = 10.0);
  ~Progress();  ///< calls finish() and stops the heartbeat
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
  /// The count line at this moment (mutex_ held).
  std::string count_line() const;
  /// Mode::kLog: after each log_period_s_ without a line, the count line again.
  void heartbeat();
  std::string label_, unit_;
  Mode mode_;
  double log_period_s_;
  std::FILE* out_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::chrono::steady_clock::time_point start_, last_shown_;
  int first_done_ = -1, done_ = 0, total_ = 0;
  bool live_ = false, counting_ = false, stopping_ = false;
  std::thread heartbeat_;
};

}  // namespace hmd::core
