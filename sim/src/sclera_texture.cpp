#include "hmd/sim/sclera_texture.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "hmd/core/random.hpp"

namespace hmd::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr int kTrees = 40;        ///< vessel trees at weight 1
constexpr double kStepMm = 0.25;  ///< a segment's length: its chord sags 0.7 µm below the sphere
constexpr double kCellRad = 2.0 * kDeg;
constexpr int kRows = 90, kCols = 180;

Vec3 direction(double theta, double phi) {
  return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
}

double azimuth(const Vec3& u) {
  const double phi = std::atan2(u.y(), u.x());
  return phi < 0.0 ? phi + kTwoPi : phi;
}

}  // namespace

double vessel_transmittance(double radius_mm, double offset_mm) {
  if (!(std::abs(offset_mm) < radius_mm)) return 1.0;
  return std::exp(-4.0 * kBloodAbsorptionPerMm * std::sqrt(radius_mm * radius_mm - offset_mm * offset_mm));
}

ScleraPattern::ScleraPattern(const ScleraTexture& texture, const Pose& hmd_from_eye, double radius_mm,
                             double limbus_rad)
    : eye_from_hmd_(hmd_from_eye.inverse()), radius_(radius_mm) {
  // A vessel being drawn: where it is, its heading (rad from the meridian towards the limbus), its
  // radius where it starts (mm), where it ends (polar angle) and how deep in its tree it is.
  struct Tip {
    double theta, phi, heading, start_radius, end_theta;
    int depth;
  };
  const auto end_theta = [&](core::Rng& rng) { return limbus_rad + (1.0 + 3.0 * rng.uniform()) / radius_mm; };
  const int trees = static_cast<int>(std::lround(std::clamp(texture.vessels, 0.0, 1.0) * kTrees));
  int vessel = 0;
  for (int k = 0; k < trees; ++k) {
    // Each tree from its own stream: a larger weight adds trees and keeps the earlier ones.
    core::Rng rng(texture.seed, 0x5C1E0000u + static_cast<std::uint64_t>(k));
    // Trunks rise from the fornix, beyond what the fissure shows, 60–140 µm across.
    std::vector<Tip> todo{{(100.0 + 15.0 * rng.uniform()) * kDeg, kTwoPi * rng.uniform(), 0.0,
                           0.03 + 0.04 * rng.uniform(), end_theta(rng), 0}};
    while (!todo.empty()) {
      Tip t = todo.back();
      todo.pop_back();
      const double theta0 = t.theta, step = kStepMm / radius_mm;
      Vec3 from = direction(t.theta, t.phi);
      double from_radius = t.start_radius;
      while (t.theta > t.end_theta) {
        t.theta -= step * std::cos(t.heading);
        t.phi += step * std::sin(t.heading) / std::sin(t.theta);
        t.heading = std::clamp(t.heading + 0.15 * rng.normal(), -1.0, 1.0);
        // Tapering to a quarter of its start by its end.
        const double progress = std::clamp((theta0 - t.theta) / (theta0 - t.end_theta), 0.0, 1.0);
        const double r = t.start_radius * (1.0 - 0.75 * progress);
        const Vec3 to = direction(t.theta, t.phi);
        vessels_.push_back({from, to, from_radius, r, vessel});
        from = to;
        from_radius = r;
        if (t.depth < 2 && rng.uniform() < 0.03)
          todo.push_back({t.theta, t.phi, t.heading + (rng.uniform() < 0.5 ? -0.6 : 0.6), 0.6 * r,
                          end_theta(rng), t.depth + 1});
      }
      ++vessel;
    }
  }
  index();
}

void ScleraPattern::index() {
  cells_.assign(static_cast<size_t>(kRows) * kCols, {});
  for (size_t s = 0; s < vessels_.size(); ++s) {
    const Segment& g = vessels_[s];
    const double reach = std::max(g.radius_a, g.radius_b) / radius_;
    const double ta = std::acos(std::clamp(g.a.z(), -1.0, 1.0)),
                 tb = std::acos(std::clamp(g.b.z(), -1.0, 1.0));
    const double t_lo = std::min(ta, tb) - reach, t_hi = std::max(ta, tb) + reach;
    const double pa = azimuth(g.a), span = std::remainder(azimuth(g.b) - pa, kTwoPi);
    const double widen = reach / std::max(std::sin(std::max(t_lo, 1e-3)), 1e-3);
    const double p_lo = std::min(pa, pa + span) - widen, p_hi = std::max(pa, pa + span) + widen;
    const int r0 = std::max(0, static_cast<int>(std::floor(t_lo / kCellRad)));
    const int r1 = std::min(kRows - 1, static_cast<int>(std::floor(t_hi / kCellRad)));
    const int c0 = static_cast<int>(std::floor(p_lo / kCellRad)),
              c1 = static_cast<int>(std::floor(p_hi / kCellRad));
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c)
        cells_[static_cast<size_t>(r) * kCols + ((c % kCols) + kCols) % kCols].push_back(static_cast<int>(s));
  }
}

double ScleraPattern::operator()(const Vec3& point_in_hmd) const {
  if (vessels_.empty()) return 1.0;
  const Vec3 u = (eye_from_hmd_ * point_in_hmd).normalized();
  const int row = std::min(kRows - 1, static_cast<int>(std::acos(std::clamp(u.z(), -1.0, 1.0)) / kCellRad));
  const int col = std::min(kCols - 1, static_cast<int>(azimuth(u) / kCellRad));
  // Per vessel its darkest crossing (its segments overlap at their joints); vessels multiply.
  double factor = 1.0, darkest = 1.0;
  int current = -1;
  for (const int s : cells_[static_cast<size_t>(row) * kCols + col]) {
    const Segment& g = vessels_[s];
    if (g.vessel != current) {
      factor *= darkest;
      darkest = 1.0;
      current = g.vessel;
    }
    const Vec3 ab = g.b - g.a;
    const double t = std::clamp((u - g.a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    const double d = (u - (g.a + t * ab)).norm() * radius_;
    darkest = std::min(darkest, vessel_transmittance(g.radius_a + t * (g.radius_b - g.radius_a), d));
  }
  return factor * darkest;
}

}  // namespace hmd::sim
