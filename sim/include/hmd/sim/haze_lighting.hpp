// The light that haze on the optics scatters towards the camera (docs/rendering.md, "Appearance"):
// next-event estimation from a point on a hazy face to every LED, straight and by way of its image
// in the anterior cornea (the glints, whose scattered light is the halo round them). The corneal
// image is paraxial: the cornea a convex mirror of its vertex radius, the image on the line from
// the LED to its centre of curvature, its intensity the LED's times Fresnel's reflectance at the
// mirror point times the mirror's (v/u)². Shadow segments are straight (a light seen by way of any
// other surface is not counted). Which lights a face sees is cached on a 1 mm grid over it.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "hmd/core/lazy_array.hpp"
#include "hmd/sim/optics_haze.hpp"
#include "hmd/sim/render_geometry.hpp"

namespace hmd::sim {

class HazeLighting {
 public:
  /// The scene's hazy faces: every lens surface with the lens's TIS (its smears on the eye-side
  /// surface only) and the hot mirror's coated face, the smears each from their own stream.
  HazeLighting(const Scene& scene, const RenderGeometry& geometry);
  bool on() const { return !faces_.empty(); }
  bool hazy(int primitive) const { return face(primitive) != nullptr; }
  /// The TIS at a hit (0 off the hazy faces).
  double tis(const Hit& hit) const;
  /// The radiance (W/(mm²·sr)) a unit weight of scatter sends back along the branch that met `hit`
  /// (on a hazy face; `facing` its normal towards that branch): the lights' irradiance weighted by
  /// the Henyey–Greenstein lobe round `reflected` times `r` on the branch's side, and round
  /// `refracted` (when any) times `t` beyond. Counts its shadow segments in `shadow_rays`.
  double glare(const Hit& hit, const Vec3& facing, double r, const Vec3& reflected, double t,
               const std::optional<Vec3>& refracted, std::uint64_t& shadow_rays) const;

 private:
  /// A light's path to a point: its direction (unit), the irradiance it brings there across that
  /// direction (W/mm², before shadows), and the point where it must arrive unblocked from (the
  /// light, or its corneal mirror point, which the light must reach unblocked too).
  struct Path {
    Vec3 direction = Vec3::UnitZ();
    double irradiance = 0.0;
    Vec3 via = Vec3::Zero();
    bool corneal = false;
  };
  bool direct(int light, const Vec3& point, Path& path) const;
  bool corneal(int light, const Vec3& point, Path& path) const;
  bool blocked(const Vec3& point, int primitive, int light, const Path& path,
               std::uint64_t& shadow_rays) const;

  struct Node {
    std::uint64_t direct = 0, corneal = 0;  ///< bit i: light i's path reaches the node unblocked
    bool known = false;                     ///< the node lies on the surface's sag domain
  };
  struct Face {
    int primitive = -1;
    HazeLayer layer;
    Pose local_from_hmd;
    double half = 0.0;  ///< the grid's half-width, mm
    int side = 0;       ///< nodes along x and along y (0: no grid)
    core::LazyArray<Node> nodes;
  };
  const Face* face(int primitive) const;
  const Node& node(const Face& f, int row, int column) const;
  /// The paths all four corners of the cell round `point` see, and those any of them sees.
  bool cell(const Face& f, const Vec3& point, Node& all, Node& any) const;

  const RenderGeometry& geometry_;
  std::vector<Face> faces_;
  int cornea_ = -1;             ///< the anterior cornea's primitive
  Pose cornea_from_hmd_;        ///< its local frame
  Vec3 centre_ = Vec3::Zero();  ///< its centre of curvature, HMD frame
  double radius_ = 0.0, n_cornea_ = 1.0;
  std::vector<Vec3> images_;  ///< each light's corneal image
};

}  // namespace hmd::sim
