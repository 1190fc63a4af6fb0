// The sclera's near-infrared detail (docs/rendering.md, "Appearance"): conjunctival vessels as
// meandering, tapering, branching lines that run from the fornix towards the limbus over the white,
// each darkening the sclera under it by its blood's absorption on the way in and out
// (Beer–Lambert). A function of the direction from the eyeball's centre in the eye frame, so the
// vessels turn with the eye. Deterministic in (point, seed).
#pragma once

#include <cstdint>
#include <vector>

#include "hmd/optics/frames.hpp"

namespace hmd::sim {

using optics::Pose;
using optics::Vec3;

struct ScleraTexture {
  double vessels = 0.0;  ///< 0–1: up to 40 vessel trees (0: the uniform sclera of earlier renders)
  std::uint64_t seed = 1;
};

/// Whole blood's absorption coefficient at 850 nm, 1/mm: 150 g/L haemoglobin, 75 % oxygenated, from
/// Prahl's tabulated molar extinction coefficients (HbO₂ 1058, Hb 691 cm⁻¹/M at 850 nm).
inline constexpr double kBloodAbsorptionPerMm = 0.52;

/// The fraction of light a vessel of radius `radius_mm` lets through at `offset_mm` from its axis,
/// crossing it twice (into the sclera and back out, near normal incidence): exp(−4 μa √(r² − d²)).
double vessel_transmittance(double radius_mm, double offset_mm);

class ScleraPattern {
 public:
  /// The vessels drawn once from the seed on an eyeball of `radius_mm` centred at the eye frame's
  /// origin; they stop 1–4 mm short of the limbus, at `limbus_rad` from the optical axis.
  ScleraPattern(const ScleraTexture& texture, const Pose& hmd_from_eye, double radius_mm, double limbus_rad);
  bool on() const { return !vessels_.empty(); }
  /// The sclera's reflectance factor (0, 1] at a point on it (HMD frame, mm).
  double operator()(const Vec3& point_in_hmd) const;

 private:
  /// A chord of the unit sphere along one vessel, with the vessel's radius (rad) at either end.
  struct Segment {
    Vec3 a, b;
    double radius_a = 0.0, radius_b = 0.0;
    int vessel = 0;
  };
  Pose eye_from_hmd_;
  double radius_ = 12.0;
  std::vector<Segment> vessels_;
  /// A grid over (polar angle, azimuth), 2° a cell: the segments within reach of each cell, in
  /// vessel order.
  std::vector<std::vector<int>> cells_;
  void index();
};

}  // namespace hmd::sim
