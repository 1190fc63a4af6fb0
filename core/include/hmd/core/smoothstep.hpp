// Hermite smoothstep: 0 up to a, 1 from b on, 3t² − 2t³ between, t = (x − a)/(b − a).
#pragma once

#include <algorithm>

namespace hmd::core {

inline double smoothstep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

}  // namespace hmd::core
