#include "hmd/sim/iris_texture.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "hmd/core/random.hpp"
#include "hmd/core/smoothstep.hpp"

namespace hmd::sim {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

/// The angle round the iris that a length of `length` (in units of the iris's width, like ρ)
/// spans at ρ: with the pupil's edge at 2 mm and the root at 6 mm, radius ∝ 0.5 + ρ.
double angle_of(double length, double rho) {
  return length / (0.5 + rho);
}

/// A value drawn uniformly from [lo, lo + span].
struct Draw {
  double lo = 0.0, span = 0.0;
  double at(core::Rng& rng) const { return lo + span * rng.uniform(); }
};

/// How a family's features are drawn (ρ and lengths in units of the iris's width, 4 mm).
struct Family {
  enum Weight { kCrypts, kFurrows, kSpots } weight;
  enum Shape { kEllipse, kRound, kArc } shape;
  int most;  ///< features at weight 1
  std::uint64_t stream;
  Draw rho, half_rho;
  Draw extent;  ///< ellipses: the half-width; arcs: the span (rad); round: unused
  Draw depth;
};
constexpr Family kFamilies[] = {
    // Crypts: 25 round the collarette, 11 in the ciliary zone, radially elongated.
    {Family::kCrypts, Family::kEllipse, 25, 0x1716, {0.18, 0.30}, {0.04, 0.06}, {0.03, 0.03}, {0.3, 0.3}},
    {Family::kCrypts, Family::kEllipse, 11, 0x1719, {0.45, 0.45}, {0.04, 0.06}, {0.03, 0.03}, {0.3, 0.3}},
    {Family::kFurrows, Family::kArc, 6, 0x1717, {0.55, 0.38}, {0.006, 0.009}, {1.0, 4.0}, {0.25, 0.25}},
    {Family::kSpots, Family::kRound, 10, 0x1718, {0.15, 0.77}, {0.012, 0.023}, {}, {0.3, 0.3}},
};

/// φ − φ0 wrapped into [−π, π).
double angle_between(double phi, double phi0) {
  return std::remainder(phi - phi0, kTwoPi);
}

}  // namespace

IrisPattern::IrisPattern(const IrisTexture& texture) : texture_(texture) {
  core::Rng fibres(texture.seed, 0x1715);
  const std::array<int, 4> cycles{29, 47, 71, 113};
  for (size_t i = 0; i < cycles.size(); ++i) {
    const double phase = kTwoPi * fibres.uniform(), drift = 6.0 * (fibres.uniform() - 0.5);
    fibres_[i] = {cycles[i], phase, drift};
  }
  // Each family from its own stream, so that raising one weight adds features without moving the
  // others; a family's first features stay where they are as its weight grows.
  for (const Family& family : kFamilies) {
    core::Rng rng(texture.seed, family.stream);
    const double weight = family.weight == Family::kCrypts    ? texture.crypts
                          : family.weight == Family::kFurrows ? texture.furrows
                                                              : texture.spots;
    for (int k = 0; k < static_cast<int>(std::lround(weight * family.most)); ++k) {
      Feature f;
      f.rho = family.rho.at(rng);
      f.phi = kTwoPi * rng.uniform();
      f.half_rho = family.half_rho.at(rng);
      const double extent = family.extent.at(rng);
      if (family.shape == Family::kArc)
        f.span = extent;
      else
        f.half_phi = angle_of(family.shape == Family::kRound ? f.half_rho : extent, f.rho);
      f.depth = family.depth.at(rng);
      features_.push_back(f);
    }
  }
  if (features_.empty()) return;
  // The features' area mean on a 128 × 512 grid (area element ∝ 0.5 + ρ).
  double sum = 0.0, area = 0.0;
  for (int i = 0; i < 128; ++i)
    for (int j = 0; j < 512; ++j) {
      const double rho = (i + 0.5) / 128.0, w = 0.5 + rho;
      sum += w * darkening(rho, kTwoPi * (j + 0.5) / 512.0);
      area += w;
    }
  scale_ = area / sum;
}

double IrisPattern::base(double rho, double phi) const {
  const double contrast = texture_.contrast;
  if (contrast == 0.0) return 1.0;
  double fibres = 0.0;
  for (const Fibre& f : fibres_) fibres += std::sin(f.cycles * phi + f.phase + f.drift * rho) / 4.0;
  const double collarette = std::exp(-std::pow((rho - 0.3) / 0.06, 2));
  const double limbal = std::clamp((rho - 0.8) / 0.2, 0.0, 1.0);
  return std::max(0.0, 1.0 + contrast * (fibres - 0.8 * collarette - 1.2 * limbal * limbal + 0.184));
}

double IrisPattern::darkening(double rho, double phi) const {
  double factor = 1.0;
  for (const Feature& f : features_) {
    const double d_rho = rho - f.rho;
    double shape = 0.0;
    if (f.span > 0.0) {  // a furrow: a Gaussian line along the arc, its ends tapered over 0.4 rad
      if (std::abs(d_rho) > 4.0 * f.half_rho) continue;
      double along = phi - f.phi;
      along -= kTwoPi * std::floor(along / kTwoPi);
      if (along > f.span) continue;
      const double taper = std::min({1.0, along / 0.4, (f.span - along) / 0.4});
      shape = std::exp(-std::pow(d_rho / f.half_rho, 2)) * taper;
    } else {  // a crypt or a spot: an ellipse with a soft rim
      if (std::abs(d_rho) >= f.half_rho) continue;
      const double q = std::pow(d_rho / f.half_rho, 2) + std::pow(angle_between(phi, f.phi) / f.half_phi, 2);
      if (q >= 1.0) continue;
      shape = 1.0 - core::smoothstep(0.5, 1.0, q);
    }
    factor *= 1.0 - f.depth * shape;
  }
  return factor;
}

double IrisPattern::operator()(double rho, double phi) const {
  const double b = base(rho, phi);
  return features_.empty() ? b : b * darkening(rho, phi) * scale_;
}

}  // namespace hmd::sim
