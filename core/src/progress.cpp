#include "hmd/core/progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "hmd/core/check.hpp"

namespace hmd::core {
namespace {

constexpr double kTerminalPeriodS = 0.1;

double seconds_between(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

std::string progress_line(const std::string& label, const std::string& unit, int done, int total, double rate,
                          double elapsed_s) {
  char buffer[320];
  int n = std::snprintf(buffer, sizeof buffer, "%s: %d/%d %s", label.c_str(), done, total, unit.c_str());
  if (rate > 0.0 && n > 0 && n < static_cast<int>(sizeof buffer)) {
    const long eta = std::lround(std::max(0, total - done) / rate);
    n += std::snprintf(buffer + n, sizeof buffer - static_cast<size_t>(n), ", %.2f %s/s, ETA %ld:%02ld", rate,
                       unit.c_str(), eta / 60, eta % 60);
  }
  if (elapsed_s >= 0.0 && n > 0 && n < static_cast<int>(sizeof buffer)) {
    const long t = std::lround(elapsed_s);
    std::snprintf(buffer + n, sizeof buffer - static_cast<size_t>(n), ", %ld:%02ld elapsed", t / 60, t % 60);
  }
  return buffer;
}

Progress::Progress(std::string label, std::string unit, bool quiet, std::FILE* out)
    : Progress(std::move(label), std::move(unit),
               quiet ? Mode::kQuiet : (::isatty(::fileno(out)) ? Mode::kTerminal : Mode::kLog), out) {}

Progress::Progress(std::string label, std::string unit, Mode mode, std::FILE* out, double log_period_s)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      mode_(mode),
      log_period_s_(log_period_s),
      out_(out),
      start_(std::chrono::steady_clock::now()),
      last_shown_(start_) {
  if (mode_ == Mode::kLog) heartbeat_ = std::thread([this] { heartbeat(); });
}

Progress::~Progress() {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (heartbeat_.joinable()) heartbeat_.join();
  finish();
}

std::string Progress::count_line() const {
  const double t = seconds_between(start_, std::chrono::steady_clock::now());
  const double rate = t > 0.0 && first_done_ >= 0 ? (done_ - first_done_) / t : 0.0;
  return progress_line(label_, unit_, done_, total_, rate, mode_ == Mode::kLog ? t : -1.0);
}

void Progress::heartbeat() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stopping_) {
    const auto due = last_shown_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                       std::chrono::duration<double>(log_period_s_));
    if (wake_.wait_until(lock, due, [this] { return stopping_; })) return;
    if (counting_ && std::chrono::steady_clock::now() >= due && done_ < total_) emit(count_line(), false);
  }
}

void Progress::finish() {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (live_) std::fputc('\n', out_);
  live_ = false;
}

void Progress::emit(const std::string& line, bool last) {
  const auto now = std::chrono::steady_clock::now();
  const double since = seconds_between(last_shown_, now);
  if (mode_ == Mode::kQuiet) return;
  if (mode_ == Mode::kTerminal) {
    if (!last && live_ && since < kTerminalPeriodS) return;
    std::fprintf(out_, "\r%s   ", line.c_str());
    live_ = !last;
    if (last) std::fputc('\n', out_);
  } else {
    if (!last && since < log_period_s_) return;
    std::fprintf(out_, "%s\n", line.c_str());
  }
  std::fflush(out_);
  last_shown_ = now;
}

void Progress::update(int done, int total) {
  HMD_CHECK(done >= 0 && done <= total, "progress " + std::to_string(done) + " of " + std::to_string(total));
  const std::lock_guard<std::mutex> lock(mutex_);
  if (first_done_ < 0) first_done_ = done - 1;
  done_ = done;
  total_ = total;
  counting_ = true;
  emit(count_line(), done >= total);
}

void Progress::status(const std::string& text) {
  const std::lock_guard<std::mutex> lock(mutex_);
  emit(label_ + ": " + text, false);
}

}  // namespace hmd::core
