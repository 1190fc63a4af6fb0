#include "hmd/sim/optics_haze.hpp"

#include "hmd/sim/optics_dust.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "hmd/core/random.hpp"
#include "hmd/core/smoothstep.hpp"

namespace hmd::sim {

HazeLayer::HazeLayer(double tis, int smears, double radius_mm, double half_width, double half_height,
                     const Pose& hmd_from_local, std::uint64_t seed, std::uint64_t stream)
    : local_from_hmd_(hmd_from_local.inverse()), tis_(tis) {
  core::Rng rng(seed, stream);
  for (int k = 0; k < smears; ++k) {
    Smear s;
    s.centre = draw_on_face(rng, radius_mm, half_width, half_height);
    // A film of 4–12 mm across, up to 2.5 : 1 long, scattering 4–20 % at its heart; every second one
    // a fingerprint whose ridges lie 0.40–0.55 mm apart.
    s.a = 2.0 + 4.0 * rng.uniform();
    s.b = s.a * (0.4 + 0.6 * rng.uniform());
    const double angle = std::numbers::pi * rng.uniform();
    s.cos_t = std::cos(angle);
    s.sin_t = std::sin(angle);
    s.tis = 0.04 + 0.16 * rng.uniform();
    if (rng.uniform() < 0.5) s.ridge_mm = 0.40 + 0.15 * rng.uniform();
    smears_.push_back(s);
  }
}

double HazeLayer::at(const Vec3& point_in_hmd) const {
  double tis = tis_;
  if (!smears_.empty()) {
    const Vec3 q = local_from_hmd_ * point_in_hmd;
    for (const Smear& s : smears_) {
      const double dx = q.x() - s.centre.x(), dy = q.y() - s.centre.y();
      const double u = (s.cos_t * dx + s.sin_t * dy) / s.a, v = (-s.sin_t * dx + s.cos_t * dy) / s.b;
      const double e = std::sqrt(u * u + v * v);  // 1 on the smear's rim
      if (e >= 1.0) continue;
      double film = 1.0 - core::smoothstep(0.5, 1.0, e);  // thinning out over its outer half
      if (s.ridge_mm > 0.0)  // concentric ridges, each leaving a fifth of the film between them
        film *= 0.2 + 0.8 * (0.5 + 0.5 * std::cos(2.0 * std::numbers::pi * e * s.a / s.ridge_mm));
      tis += s.tis * film;
    }
  }
  return std::min(tis, kMaxScatter);
}

}  // namespace hmd::sim
