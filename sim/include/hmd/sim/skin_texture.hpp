// Procedural near-infrared detail of the skin round the eye (docs/rendering.md, "Skin"): a
// reflectance factor and a height field on the eyelid sheet, both functions of the point in the
// eye's rest frame (mm; origin at the eye's rotation centre, +z out of the eye, +y up), so the detail
// stays on the head whatever the gaze and lid state. Deterministic in (point, seed).
#pragma once

#include <cstdint>

#include "hmd/optics/frames.hpp"

namespace hmd::sim {

using optics::Vec3;

struct SkinTexture {
  /// Reflectance contrast (0: uniform skin, the renders before this texture; 1: the strongest
  /// published variation). Scales blotches (1.5–4 mm), pores and the darkening in wrinkles.
  double contrast = 0.0;
  /// Relief (0: flat; 1: pores 20 µm and wrinkles 30 µm deep, the lid crease 0.25 mm).
  double relief = 0.0;
  std::uint64_t seed = 1;
  bool on() const { return contrast > 0.0 || relief > 0.0; }
};

/// The skin's reflectance factor at a point (rest frame, mm): ≥ 0, mean over the sheet ≈ 1.
double skin_albedo_factor(const Vec3& point_in_orbit, const SkinTexture& texture);

/// The skin's height above its mesh at a point (rest frame, mm; < 0 in pores, wrinkles and the
/// crease).
double skin_height(const Vec3& point_in_orbit, const SkinTexture& texture);

/// The shading normal bent by the relief: n − ∇h projected on the tangent plane, normalised (`normal`
/// unit, rest frame). ∇h's tangential part by central differences along two tangents with a 1 µm
/// step (the finest feature, a pore's 30 µm radius, is 30 steps wide).
Vec3 skin_bumped_normal(const Vec3& point_in_orbit, const Vec3& normal, const SkinTexture& texture);

}  // namespace hmd::sim
