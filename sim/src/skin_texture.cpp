#include "hmd/sim/skin_texture.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "hmd/core/random.hpp"
#include "hmd/optics/frames.hpp"

namespace hmd::sim {
namespace {

std::uint64_t layer_hash(std::uint64_t seed, std::uint64_t layer) {
  return core::mix64(seed ^ core::mix64(layer));
}

/// A hashed lattice value in [−1, 1] for integer cell (x, y, z) of one noise layer (its layer_hash).
double lattice(std::int64_t x, std::int64_t y, std::int64_t z, std::uint64_t layer_hash) {
  std::uint64_t h = core::mix64(layer_hash ^ static_cast<std::uint64_t>(x));
  h = core::mix64(h ^ static_cast<std::uint64_t>(y));
  h = core::mix64(h ^ static_cast<std::uint64_t>(z));
  return static_cast<double>(h >> 11) * 0x1.0p-52 - 1.0;
}

double fade(double t) {
  return t * t * t * (t * (6.0 * t - 15.0) + 10.0);
}

/// Value noise of unit cell size: the lattice values blended with quintic weights (C² smooth).
/// Corners of weight 0 (a coordinate on the lattice, as in the noises along one or two axes) are
/// skipped: they add exactly 0.
double value_noise(const Vec3& p, std::uint64_t seed, std::uint64_t layer) {
  const Vec3 f(std::floor(p.x()), std::floor(p.y()), std::floor(p.z()));
  const auto x = static_cast<std::int64_t>(f.x()), y = static_cast<std::int64_t>(f.y()),
             z = static_cast<std::int64_t>(f.z());
  const double u = fade(p.x() - f.x()), v = fade(p.y() - f.y()), w = fade(p.z() - f.z());
  const std::uint64_t hash = layer_hash(seed, layer);
  double sum = 0.0;
  for (int corner = 0; corner < 8; ++corner) {
    const int i = corner & 1, j = (corner >> 1) & 1, k = (corner >> 2) & 1;
    const double weight = (i ? u : 1 - u) * (j ? v : 1 - v) * (k ? w : 1 - w);
    if (weight != 0.0) sum += weight * lattice(x + i, y + j, z + k, hash);
  }
  return sum;
}

// Sizes (mm). Pores: one cell in two of a 0.35 mm lattice holds a pit of radius 30–60 µm, kept
// inside its cell so only the point's own cell needs looking at. Wrinkles: grooves 80 µm wide
// following the lid margin's arcs, 0.9–1.7 mm apart, present along about a third of their length. The upper
// lid's crease: a broad fold 9 mm (arc) above the open upper margin, as anatomy texts give (8–10 mm).
constexpr double kPoreCell = 0.35, kPoreDepth = 0.02;
constexpr double kWrinkleWidth = 0.08, kWrinkleDepth = 0.03;
constexpr double kCreaseWidth = 0.6, kCreaseDepth = 0.25;
constexpr double kUpperMarginDeg = 21.0, kCreaseAboveMarginMm = 9.0;
/// The mean of the detail terms over the lid sheet with the opposite sign (measured by
/// SkinTexture.MeanFactorIsOne over 20 seeds), so that the reflectance factor averages 1.
constexpr double kMeanDarkening = 0.0112;

/// The pore pit's profile at p: 1 at a pore's centre falling to 0 at its rim; 0 outside pores.
double pore(const Vec3& p, std::uint64_t seed) {
  const Vec3 q = p / kPoreCell;
  const Vec3 f(std::floor(q.x()), std::floor(q.y()), std::floor(q.z()));
  const auto x = static_cast<std::int64_t>(f.x()), y = static_cast<std::int64_t>(f.y()),
             z = static_cast<std::int64_t>(f.z());
  const auto cell = [&](std::uint64_t layer) { return lattice(x, y, z, layer_hash(seed, layer)); };
  if (cell(11) < 0.0) return 0.0;                                        // half the cells
  const double radius = (30e-3 + 15e-3 * (cell(12) + 1.0)) / kPoreCell;  // cells
  const double room = 0.5 - radius;
  const Vec3 centre = f + Vec3::Constant(0.5) + room * Vec3(cell(13), cell(14), cell(15));
  const double r2 = (q - centre).squaredNorm() / (radius * radius);
  return r2 >= 1.0 ? 0.0 : (1.0 - r2) * (1.0 - r2);
}

/// The wrinkle grooves' profile at p: up to 1 in a groove's trough, 0 between grooves.
double wrinkles(const Vec3& p, std::uint64_t seed) {
  const double radius = p.norm();
  const double azimuth = std::atan2(p.x(), p.z());
  const double elevation = std::asin(std::clamp(p.y() / radius, -1.0, 1.0));
  // Arc length up the lid, bent by a slow noise so the grooves wander.
  const double s = radius * elevation + 0.5 * value_noise(Vec3(radius * azimuth / 4.0, 0.0, 0.0), seed, 21);
  const double spacing = 1.3 + 0.4 * value_noise(Vec3(radius * azimuth / 6.0, 3.5, 0.0), seed, 22);
  const double line = std::floor(s / spacing);
  const double off = (s - (line + 0.5) * spacing) / kWrinkleWidth;
  // Each groove fades in and out along its length; most of each is absent.
  const double presence =
      std::clamp(2.0 * value_noise(Vec3(radius * azimuth / 2.5, line * 7.31, 0.0), seed, 23) - 0.3, 0.0, 1.0);
  return presence * std::exp(-off * off);
}

/// The upper lid crease's profile: 1 along the fold, falling off over its width.
double crease(const Vec3& p, std::uint64_t seed) {
  const double radius = p.norm();
  if (p.y() <= 0.0) return 0.0;
  const double elevation = std::asin(std::clamp(p.y() / radius, -1.0, 1.0));
  const double azimuth = std::atan2(p.x(), p.z());
  const double fold = kUpperMarginDeg * std::numbers::pi / 180.0 * std::cos(0.9 * azimuth) * radius +
                      kCreaseAboveMarginMm +
                      0.8 * value_noise(Vec3(radius * azimuth / 5.0, 0.0, 9.0), seed, 31);
  const double off = (radius * elevation - fold) / kCreaseWidth;
  return std::exp(-off * off);
}

}  // namespace

double skin_albedo_factor(const Vec3& point_in_orbit, const SkinTexture& t) {
  if (t.contrast == 0.0) return 1.0;
  const Vec3& p = point_in_orbit;
  const double blotches = 0.6 * value_noise(p / 4.0, t.seed, 1) + 0.4 * value_noise(p / 1.5, t.seed, 2);
  // Pores and grooves hold shadowed, moister skin: darker in the NIR. The constant keeps the mean at 1
  // (their mean darkening over the sheet, measured by SkinTexture.MeanFactorIsOne).
  const double detail = 0.2 * blotches - 0.5 * pore(p, t.seed) - 0.2 * wrinkles(p, t.seed) -
                        0.3 * crease(p, t.seed) + kMeanDarkening;
  return std::max(0.0, 1.0 + t.contrast * detail);
}

double skin_height(const Vec3& point_in_orbit, const SkinTexture& t) {
  if (t.relief == 0.0) return 0.0;
  const Vec3& p = point_in_orbit;
  return -t.relief * (kPoreDepth * pore(p, t.seed) + kWrinkleDepth * wrinkles(p, t.seed) +
                      kCreaseDepth * crease(p, t.seed));
}

Vec3 skin_bumped_normal(const Vec3& point_in_orbit, const Vec3& normal, const SkinTexture& t) {
  if (t.relief == 0.0) return normal;
  constexpr double step = 1e-3;
  // Only the gradient's tangential part bends the normal: differences along two tangents.
  Vec3 u, v;
  optics::orthonormal_basis(normal, u, v);
  Vec3 tangential = Vec3::Zero();
  for (const Vec3& axis : {u, v})
    tangential +=
        (skin_height(point_in_orbit + step * axis, t) - skin_height(point_in_orbit - step * axis, t)) /
        (2.0 * step) * axis;
  return (normal - tangential).normalized();
}

}  // namespace hmd::sim
