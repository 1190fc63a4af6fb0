// Haze and smears on the headset's optics (docs/rendering.md, "Appearance"): a share of the light
// meeting the lens's surfaces or the hot mirror's coated face (its total integrated scatter, TIS)
// leaves the specular direction and spreads into a Henyey–Greenstein lobe round it (reflected and
// transmitted in Fresnel's or the coating's proportions). The surfaces' own roughness gives a uniform
// TIS; smears (grease films and fingerprints) add patches of more on the lens's eye-side surface
// and the mirror's coated face. Scattered LED light is the veiling glare that greys a real pupil.
#pragma once

#include <cstdint>
#include <vector>

#include "hmd/optics/frames.hpp"

namespace hmd::sim {

using optics::Pose;
using optics::Vec3;

/// The lobe's asymmetry (mean cosine from the specular direction): a choice, docs/rendering.md.
inline constexpr double kHazeAsymmetry = 0.8;
/// The most a surface scatters where smears overlap (TIS, a fraction).
inline constexpr double kMaxScatter = 0.5;

/// The scene's `headset.haze` (0 everywhere: clear optics, the renders before haze).
struct OpticsHaze {
  double lens = 0.0;        ///< TIS of each lens surface, 0–0.1
  double hot_mirror = 0.0;  ///< TIS of the mirror's coated face, 0–0.1
  double smears = 0.0;      ///< 0–1: up to 6 smears on the lens's eye side and 4 on the mirror
  std::uint64_t seed = 1;   ///< the smears' seed
  bool on() const { return lens > 0.0 || hot_mirror > 0.0 || smears > 0.0; }
};

/// The scatter of one surface, in its local frame (x, y in mm; the surface's axis +z).
class HazeLayer {
 public:
  HazeLayer() = default;
  /// A uniform `tis` plus `smears` patches spread over the disc of `radius_mm` (or the
  /// `half_width` × `half_height` rectangle when both are > 0), from `stream` of `seed`.
  HazeLayer(double tis, int smears, double radius_mm, double half_width, double half_height,
            const Pose& hmd_from_local, std::uint64_t seed, std::uint64_t stream);
  /// The TIS at a point on the surface (HMD frame, mm), at most kMaxScatter.
  double at(const Vec3& point_in_hmd) const;

 private:
  struct Smear {
    optics::Vec2 centre = optics::Vec2::Zero();  ///< mm
    double a = 0.0, b = 0.0;          ///< semi-axes, mm
    double cos_t = 1.0, sin_t = 0.0;  ///< orientation of the a axis
    double tis = 0.0;                 ///< its scatter at the centre
    double ridge_mm = 0.0;            ///< a fingerprint's ridge period (0: a plain film)
  };
  Pose local_from_hmd_;
  double tis_ = 0.0;
  std::vector<Smear> smears_;
};

}  // namespace hmd::sim
