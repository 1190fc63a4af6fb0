// Direct light on the diffuse surfaces outside the eye: next-event estimation to every light, each a
// point at its disc's centre, straight and by way of the hot mirror's coated face (the light's
// mirror image). A shadow segment that meets any surface, refracting ones included, is blocked
// (docs/rendering.md says why that is exact here), except a wearer's spectacle lens: light through
// it comes along its refracted path (SpectacleLighting), blocked where the straight segment is.
// Irradiance in W/mm².
//
// Per frame, the irradiance of the skin meshes (at their vertices, both faces) and of the sclera (on a
// grid over the eyeball) is cached, with which lights each node sees; a node is solved the first time
// a hit needs it, so a frame pays only for the nodes its pixels reach (a node depends on itself
// alone: the same values for any thread count). A hit whose surrounding nodes all see the same
// lights is interpolated (the irradiance is smooth there); one near a shadow edge, where they
// differ, is computed exactly. The error is measured in tests/render_test.cpp.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "hmd/core/lazy_array.hpp"
#include "hmd/sim/render_geometry.hpp"
#include "hmd/sim/spectacle_lighting.hpp"

namespace hmd::sim {

/// The direct irradiance at a hit on a diffuse surface whose facing normal is `normal`: exact, but
/// for the light through `spectacles` (when given), read from its grid. Counts its occlusion queries
/// in `shadow_rays`; `visibility`, when given, receives a hash of which light paths reach the point;
/// `vector`, the vector irradiance V = Σ I·w/d² (w the unit direction of each light path reaching
/// the point, those whose straight segment lies above its horizon), so that E = V·normal.
double direct_irradiance(const Scene& scene, const RenderGeometry& geometry, const Hit& hit,
                         const Vec3& normal, std::uint64_t& shadow_rays,
                         const SpectacleLighting* spectacles = nullptr, std::uint64_t* visibility = nullptr,
                         Vec3* vector = nullptr);

struct SurfaceLightingOptions {
  int sclera_polar = 48;       ///< grid rows from the limbus to 120° off the optical axis
  int sclera_azimuthal = 128;  ///< grid columns round the eye
  std::string validate() const;
};

class SurfaceLighting {
 public:
  /// Sets up the caches (their nodes are solved on first use; safe from any number of threads).
  SurfaceLighting(const Scene& scene, const RenderGeometry& geometry,
                  const SurfaceLightingOptions& options = {});
  /// The interpolated irradiance at a hit on a cached surface (seen from side `front`); the exact
  /// one (direct_irradiance) elsewhere.
  double irradiance(const Hit& hit, bool front, const Vec3& normal, std::uint64_t& shadow_rays) const;
  /// The normal a hit is shaded with on side `front`: on meshes the vertex normals (area-weighted
  /// means of their faces') interpolated, so the skin shades smoothly; else the facing normal.
  Vec3 shading_normal(const Hit& hit, bool front) const;
  /// A hit on the eyelids' skin (FaceKind::kSkin) with the scene's SkinTexture: the irradiance on
  /// its relief and, in `albedo_factor`, the texture's reflectance factor. Where the cached nodes
  /// agree the relief's normal n' is shaded as E + V·(n' − n) with the interpolated irradiance E and
  /// vector irradiance V at the smooth normal n (the approximation keeps the lights above n's
  /// horizon; error in docs/rendering.md); near a shadow edge E(n') is computed exactly.
  double skin_irradiance(const Hit& hit, bool front, double& albedo_factor, std::uint64_t& shadow_rays) const;

 private:
  const Scene& scene_;
  const RenderGeometry& geometry_;
  SurfaceLightingOptions options_;
  std::optional<SpectacleLighting> spectacles_;  ///< when the eye wears spectacles
  const SpectacleLighting* through() const { return spectacles_ ? &*spectacles_ : nullptr; }
  int sclera_ = -1;
  Pose eye_from_hmd_;
  double theta0_ = 0.0, theta1_ = 0.0;  ///< the sclera grid's polar range, rad from the optical axis
  struct Node {
    double irradiance = 0.0;
    std::uint64_t visibility = 0;
    Vec3 vector = Vec3::Zero();  ///< vector irradiance (meshes only)
  };
  int bounce_rays_ = 0;
  /// Vertex v of mesh primitive k, face `front`: its direct light.
  const Node& vertex_node(int k, int v, bool front) const;
  /// … its one-bounce irradiance (skin meshes, the wet tissue at the lids): `bounce_rays_`
  /// cosine-weighted rays, each seeing the
  /// direct light the surface it meets reflects (skin, lashes, sclera, from their caches).
  double vertex_bounce(int k, int v, bool front) const;
  const Node& sclera_node(int row, int column) const;
  /// The cached direct irradiance at a hit on a cached surface; with `agreeing`, only where the
  /// nodes round it see the same lights.
  bool cached(const Hit& hit, bool front, bool agreeing, double& value) const;
  double bounce(const Hit& hit, bool front) const;  ///< interpolated from the vertices; 0 when off
  /// The triangle of a mesh hit (its vertex indices).
  const std::array<int, 3>& triangle(const Hit& hit) const;
  Pose orbit_from_hmd_;  ///< the eye's rest frame, in which the skin texture is defined
  core::LazyArray<Node> sclera_grid_;
  /// Per primitive (empty unless a mesh): each vertex's direct light on the front and back faces,
  /// and (skin meshes with the bounce on) its bounce.
  std::vector<core::LazyArray<Node>> front_, back_;
  std::vector<core::LazyArray<double>> bounce_front_, bounce_back_;
  std::vector<std::vector<Vec3>> normals_;  ///< per mesh primitive: unit vertex normals
};

}  // namespace hmd::sim
