// An array whose elements are solved on first use: the first thread to ask solves an element, a
// thread asking meanwhile waits for it, later ones read it. Where an element's value depends on its
// index alone, what any reader sees is the same for any thread count and order.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

namespace hmd::core {

template <class T>
class LazyArray {
 public:
  explicit LazyArray(std::size_t size = 0)
      : values_(size), state_(size > 0 ? std::make_unique<std::atomic<std::uint8_t>[]>(size) : nullptr) {}
  std::size_t size() const { return values_.size(); }
  bool empty() const { return values_.empty(); }
  /// Element i, from `solve(i)` the first time (`solve` must not throw).
  template <class Solve>
  const T& get(std::size_t i, const Solve& solve) const {
    std::atomic<std::uint8_t>& state = state_[i];
    if (state.load(std::memory_order_acquire) != kSolved) {
      std::uint8_t expected = kUnsolved;
      if (state.compare_exchange_strong(expected, kSolving, std::memory_order_acq_rel)) {
        values_[i] = solve(i);
        state.store(kSolved, std::memory_order_release);
      } else {
        while (state.load(std::memory_order_acquire) != kSolved) std::this_thread::yield();
      }
    }
    return values_[i];
  }

 private:
  static constexpr std::uint8_t kUnsolved = 0, kSolving = 1, kSolved = 2;
  mutable std::vector<T> values_;
  std::unique_ptr<std::atomic<std::uint8_t>[]> state_;
};

}  // namespace hmd::core
