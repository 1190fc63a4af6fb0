// Light on the eye's diffuse surfaces (sclera, skin, lashes, caruncle) through a wearer's spectacle
// lens, by manifold next-event estimation as IrisLighting does for the iris: for a point x and an
// LED at L, the specular-path solver finds the refracted path x → back face → front face → L, and
// the irradiance it brings on a surface of unit normal n is
//     E = I(θ_L) · T_back · T_front · dω_L/dA_⊥ · max(0, w·n),
// w the path's unit direction at x, dA_⊥ the area its ray tube covers across w per solid angle at the
// LED (central differences of forward traces LED → front → back → the plane through x across w),
// T the coating's transmittances. The two factors I·T·dω/dA_⊥ and w are solved per LED on a grid
// over the diffuse surfaces' box (a node the first time a hit needs it; each node depends on itself
// alone, so any thread count gives the same values) and read trilinearly: an approximation, by name,
// whose error docs/rendering.md ("Spectacles") states. Irradiance in W/mm², lengths in mm.
#pragma once

#include <array>
#include <optional>
#include <vector>

#include "hmd/core/lazy_array.hpp"
#include "hmd/optics/chain.hpp"
#include "hmd/optics/specular_path.hpp"
#include "hmd/sim/render_geometry.hpp"

namespace hmd::sim {

/// The path solver's settings for the refracted light paths (IrisLighting, SpectacleLighting).
optics::PathSolverOptions refracted_path_options();

/// The area (mm²) that rays leaving `source` round the unit direction `emitted` cover per steradian
/// on the last surface of `towards_target` (a plane through the target point), by central
/// differences at the launch-direction step 1e-5 rad (moves the landing point by ~2e-4 mm, where
/// the traces' 1e-13 mm noise is 1e-9 relative and the O(δ²) truncation smaller). nullopt when a
/// trace fails.
std::optional<double> landing_area_per_sr(const optics::Chain& towards_target, const Vec3& source,
                                          const Vec3& emitted);

class SpectacleLighting {
 public:
  /// Grid spacing (mm) of the solved nodes. The grid spans the box of the eyeball and the diffuse
  /// meshes (skin, lashes, wet tissue), within kReachMm of the eye's rotation centre.
  static constexpr double kSpacingMm = 2.0;
  static constexpr double kReachMm = 40.0;

  /// Nothing is solved here. Requires scene.spectacle_lens().
  SpectacleLighting(const Scene& scene, const RenderGeometry& geometry);

  /// The light of one LED arriving through the lens: E = irradiance · max(0, direction · n).
  struct Incoming {
    double irradiance = 0.0;         ///< W/mm² across `direction`
    Vec3 direction = Vec3::UnitZ();  ///< unit, from the point towards the lens along the path
  };
  /// Light `light`'s refracted light at x, read from the grid; nullopt outside the grid or where a
  /// node round x has no path through both faces' apertures (the lens's rim).
  std::optional<Incoming> at(size_t light, const Vec3& x) const;
  /// The same solved at x itself (for measuring the grid's error).
  std::optional<Incoming> exact(size_t light, const Vec3& x) const;

 private:
  const RenderGeometry& geometry_;
  optics::Chain out_, in_;           ///< x → back → front, and LED → front → back
  std::vector<int> out_primitives_;  ///< the render primitive of each surface of out_
  Vec3 origin_ = Vec3::Zero();       ///< the grid's corner node
  std::array<int, 3> count_{};       ///< nodes along x, y, z
  struct Node {
    bool valid = false;
    Incoming in;
  };
  std::vector<core::LazyArray<Node>> nodes_;  ///< per light
};

}  // namespace hmd::sim
