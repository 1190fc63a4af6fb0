// Direct light on the iris through the cornea, by manifold next-event estimation (Hanika et al.
// 2015): for an iris point x and an LED at L, the specular-path solver finds the refracted path
// x → posterior cornea → anterior cornea → L, and the irradiance it brings is
//     E = I(θ_L) · T₁ · T₂ · dω_L / dA_x,
// with I the LED's intensity towards the path, T the Fresnel transmittances of the two interfaces and
// dω_L/dA_x the path's Jacobian (solid angle at the LED per unit iris area), from central differences
// of forward traces LED → cornea → iris plane. With spectacles the path also crosses their lens's two
// surfaces (their coating's transmittance). Exact per point (no noise, the cornea's focusing
// included); the renderer interpolates it from a polar grid over the iris (docs/rendering.md gives
// the interpolation error). Irradiance in W/mm².
#pragma once

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "hmd/sim/render_geometry.hpp"

namespace hmd::sim {

struct IrisLightingOptions {
  /// Grid rings at the centres of `radial` equal steps from the pupil edge to the iris root (not on
  /// the two edges: at the root the iris touches the posterior cornea and no path is solvable, so a
  /// node there would darken the iris's outer rim); beyond the outer ring the value is held.
  int radial = 16;
  int angular = 64;  ///< grid nodes round the iris
  std::string validate() const;
};

class IrisLighting {
 public:
  /// Solves every grid node (in parallel, deterministically).
  IrisLighting(const Scene& scene, const RenderGeometry& geometry, const IrisLightingOptions& options = {});

  /// Interpolated irradiance at a point of the iris plane (HMD frame), W/mm².
  double irradiance(const Vec3& point_in_hmd) const;
  /// The exact value, solved at that point (each light's path from its path to the nearest node).
  double irradiance_exact(const Vec3& point_in_hmd) const;
  /// What shadow rays straight through the cornea would give (Fresnel at both crossings, no
  /// bending): the cheap estimate this replaces, for measuring its error.
  double irradiance_straight(const Vec3& point_in_hmd) const;

  /// The bright-pupil term: the radiance (W/(mm²·sr)) leaving the pupil along `towards_cornea`
  /// (unit, in the aqueous) when the retina returns `reflectance` of the light entering the pupil
  /// into a Gaussian lobe of width `lobe` (rad) round each LED's direction: ρ·E·exp(−α²/2σ²)/(2πσ²)
  /// (the lobe's projected solid angle is 1 for σ ≪ 1). Each LED's irradiance and direction at the
  /// pupil centre stand for the whole pupil.
  double retro_radiance(const Vec3& towards_cornea, double reflectance, double lobe) const;

  /// (ρ, φ) of an iris-plane point (HMD frame) for IrisPattern.
  std::pair<double, double> polar(const Vec3& point_in_hmd) const;

  double inner_radius() const { return r0_; }  ///< mm
  double outer_radius() const { return r1_; }  ///< mm
  Pose hmd_from_iris() const { return hmd_from_iris_; }

 private:
  const Scene& scene_;
  const RenderGeometry& geometry_;
  IrisLightingOptions options_;
  Pose hmd_from_iris_, iris_from_hmd_;
  double r0_ = 0.0, r1_ = 0.0;
  /// Iris → air through the cornea (and the spectacle lens, when worn), and LED → iris plane.
  optics::Chain out_, in_;
  std::vector<int> out_primitives_;  ///< the render primitive of each surface of out_
  int cornea_ = -1;                  ///< the anterior cornea's primitive
  std::vector<double> grid_;
  std::vector<std::optional<Vec3>> paths_;  ///< per node and light: the solved path's direction
  double node_radius(int i) const;  ///< mm, ring i of the grid
  struct Incident {
    double irradiance = 0.0;         ///< W/mm²
    Vec3 direction = Vec3::UnitZ();  ///< from the point towards the cornea along the light's path
    std::optional<Vec3> path;        ///< the solved path's direction, also when blocked or unlit
  };
  /// The light's irradiance at a point; its path solved from `guess` (a direction) first, then from
  /// the straight line to the light.
  Incident incident(const Vec3& point_in_hmd, const Light& light, const Vec3* guess = nullptr) const;
  std::vector<Incident> pupil_;  ///< per light, at the pupil centre
};

}  // namespace hmd::sim
