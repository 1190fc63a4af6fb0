// Dust on the headset's optics (docs/rendering.md, "Appearance"): particles on the lens's eye-side
// surface and on the hot mirror's coated face, the two faces open to the air of the eye box. A
// particle is a flat disc on the surface that stops `opacity` of the light crossing it (both the
// reflected and the transmitted share) and reflects `albedo` of the light on its exposed face
// diffusely; seen from behind, through the glass, it is dark. Drawn once per frame from a seed.
#pragma once

#include <cstdint>
#include <vector>

#include "hmd/core/random.hpp"
#include "hmd/optics/frames.hpp"

namespace hmd::sim {

using optics::Pose;
using optics::Vec3;

/// A point drawn uniformly over the disc of `radius_mm`, or over the `half_width` × `half_height`
/// rectangle when both are > 0 (local x, y in mm): where dust and smears lie on a face.
optics::Vec2 draw_on_face(core::Rng& rng, double radius_mm, double half_width, double half_height);

/// The scene's `headset.dust`: each weight 0–1 (0: clean, the renders before dust).
struct OpticsDust {
  double lens = 0.0;        ///< up to 200 particles on the lens's eye-side surface
  double hot_mirror = 0.0;  ///< up to 100 on the mirror's coated face
  std::uint64_t seed = 1;
  bool on() const { return lens > 0.0 || hot_mirror > 0.0; }
};

/// What covers a point of a dusty surface.
struct DustCover {
  double coverage = 0.0;  ///< the fraction of the light a particle stops there (0: none)
  double albedo = 0.0;    ///< that particle's diffuse reflectance on its exposed face
};

/// The particles of one surface, in its local frame (x, y in mm; the surface's axis +z).
class DustLayer {
 public:
  DustLayer() = default;
  /// `count` particles (a weight times the surface's most) spread uniformly over the disc of
  /// `radius_mm` (or the `half_width` × `half_height` rectangle when both are > 0), from `stream`
  /// of `seed`.
  DustLayer(int count, double radius_mm, double half_width, double half_height, const Pose& hmd_from_local,
            std::uint64_t seed, std::uint64_t stream);
  bool on() const { return !particles_.empty(); }
  /// The cover at a point on the surface (HMD frame, mm).
  DustCover at(const Vec3& point_in_hmd) const;

 private:
  struct Particle {
    optics::Vec2 centre = optics::Vec2::Zero();  ///< mm
    double radius = 0.0, opacity = 0.0, albedo = 0.0;
  };
  Pose local_from_hmd_;
  std::vector<Particle> particles_;
  double x0_ = 0.0, y0_ = 0.0;  ///< the index grid's corner, mm
  int columns_ = 0, rows_ = 0;
  std::vector<std::vector<int>> cells_;  ///< per 1 mm cell: the particles reaching into it
};

}  // namespace hmd::sim
