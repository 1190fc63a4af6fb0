#include "hmd/sim/optics_dust.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "hmd/core/random.hpp"
#include "hmd/core/smoothstep.hpp"

namespace hmd::sim {
namespace {

constexpr double kCellMm = 1.0;

}  // namespace

optics::Vec2 draw_on_face(core::Rng& rng, double radius_mm, double half_width, double half_height) {
  if (half_width > 0.0 && half_height > 0.0) {
    const double x = half_width * (2.0 * rng.uniform() - 1.0);
    return {x, half_height * (2.0 * rng.uniform() - 1.0)};
  }
  const double r = radius_mm * std::sqrt(rng.uniform()), angle = 2.0 * std::numbers::pi * rng.uniform();
  return {r * std::cos(angle), r * std::sin(angle)};
}

DustLayer::DustLayer(int count, double radius_mm, double half_width, double half_height,
                     const Pose& hmd_from_local, std::uint64_t seed, std::uint64_t stream)
    : local_from_hmd_(hmd_from_local.inverse()) {
  const bool rectangle = half_width > 0.0 && half_height > 0.0;
  const double hx = rectangle ? half_width : radius_mm, hy = rectangle ? half_height : radius_mm;
  core::Rng rng(seed, stream);
  for (int k = 0; k < count; ++k) {
    Particle p;
    p.centre = draw_on_face(rng, radius_mm, half_width, half_height);
    // Specks of 20–120 µm, one in ten a flake or fibre clump of 120–400 µm.
    const bool flake = rng.uniform() < 0.1;
    p.radius = flake ? 0.06 + 0.14 * rng.uniform() : 0.01 * std::pow(6.0, rng.uniform());
    p.opacity = 0.6 + 0.4 * rng.uniform();
    p.albedo = 0.3 + 0.4 * rng.uniform();
    particles_.push_back(p);
  }
  x0_ = -hx;
  y0_ = -hy;
  columns_ = std::max(1, static_cast<int>(std::ceil(2.0 * hx / kCellMm)));
  rows_ = std::max(1, static_cast<int>(std::ceil(2.0 * hy / kCellMm)));
  cells_.assign(static_cast<size_t>(columns_) * rows_, {});
  for (size_t i = 0; i < particles_.size(); ++i) {
    const Particle& p = particles_[i];
    const int c0 = std::max(0, static_cast<int>(std::floor((p.centre.x() - p.radius - x0_) / kCellMm)));
    const int c1 =
        std::min(columns_ - 1, static_cast<int>(std::floor((p.centre.x() + p.radius - x0_) / kCellMm)));
    const int r0 = std::max(0, static_cast<int>(std::floor((p.centre.y() - p.radius - y0_) / kCellMm)));
    const int r1 =
        std::min(rows_ - 1, static_cast<int>(std::floor((p.centre.y() + p.radius - y0_) / kCellMm)));
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c)
        cells_[static_cast<size_t>(r) * columns_ + c].push_back(static_cast<int>(i));
  }
}

DustCover DustLayer::at(const Vec3& point_in_hmd) const {
  DustCover out;
  if (particles_.empty()) return out;
  const Vec3 q = local_from_hmd_ * point_in_hmd;
  const int c = static_cast<int>(std::floor((q.x() - x0_) / kCellMm)),
            r = static_cast<int>(std::floor((q.y() - y0_) / kCellMm));
  if (c < 0 || r < 0 || c >= columns_ || r >= rows_) return out;
  // Overlapping particles stop light independently; the exposed face's albedo is their
  // coverage-weighted mean.
  double clear = 1.0, reflected = 0.0, sum = 0.0;
  for (const int i : cells_[static_cast<size_t>(r) * columns_ + c]) {
    const Particle& p = particles_[i];
    const double d = std::hypot(q.x() - p.centre.x(), q.y() - p.centre.y()) / p.radius;
    if (d >= 1.0) continue;
    const double cover =
        p.opacity * (1.0 - core::smoothstep(0.85, 1.0, d));  // a soft rim, 15 % of the radius
    clear *= 1.0 - cover;
    reflected += cover * p.albedo;
    sum += cover;
  }
  out.coverage = 1.0 - clear;
  out.albedo = sum > 0.0 ? reflected / sum : 0.0;
  return out;
}

}  // namespace hmd::sim
