// Small statistics shared by the evaluations.
#pragma once

#include <cmath>
#include <vector>

namespace hmd::calib::detail {

/// The q-quantile (0 … 1) of values sorted ascending, by the rounded rank q·(n − 1), so the median
/// of an even count is one of the values; 0 for none.
inline double rank_quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  return sorted[static_cast<std::size_t>(std::lround(q * static_cast<double>(sorted.size() - 1)))];
}

}  // namespace hmd::calib::detail
