// Exact analytic optical surfaces in double precision, in their local frame: vertex at the origin,
// axis +z, the surface the graph of its sag z(r) near the vertex. Lengths in mm; curvature c = 1/R
// in 1/mm with R > 0 when the centre of curvature lies at +z.
#pragma once

#include <array>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <variant>

#include "hmd/optics/frames.hpp"

namespace hmd::optics {

struct Plane {};

struct Sphere {
  double curvature = 0.0;  ///< 1/mm
};

/// z = c r² / (1 + sqrt(1 − (1+k) c² r²)). k = 0 sphere, −1 paraboloid, < −1 hyperboloid.
struct Conic {
  double curvature = 0.0;  ///< 1/mm
  double conic = 0.0;      ///< k, dimensionless
};

/// Conic sag plus Σ A_n r^n for even n = 4…16 (A_n in mm^(1−n)); A2 is not used (it duplicates c).
struct EvenAsphere {
  static constexpr int kFirstPower = 4;
  static constexpr int kLastPower = 16;
  double curvature = 0.0;
  double conic = 0.0;
  std::array<double, 7> coefficients{};  ///< A4, A6, …, A16

  double coefficient(int power) const { return coefficients[(power - kFirstPower) / 2]; }
};

/// A spherocylindrical surface (a spectacle lens's toric face): the quadric
///     c_x x² + c_y y² + c_z z² = 2z,  c_z = (c_x + c_y) / 2,
/// on its vertex branch (c_z z ≤ 1). Its principal curvatures at the vertex are c_x along local x and
/// c_y along local y; c_x = c_y is the sphere. Approximation (docs/optics.md): a torus has circular
/// sections in both principal meridians, this quadric in neither unless c_x = c_y; it matches a torus
/// to second order at the vertex and departs from it by the sag error measured there.
struct AnamorphicQuadric {
  double curvature_x = 0.0;  ///< 1/mm
  double curvature_y = 0.0;  ///< 1/mm
};

using Shape = std::variant<Plane, Sphere, Conic, EvenAsphere, AnamorphicQuadric>;

/// No aperture: the surface is unbounded (planes) or bounded only by its sag domain.
struct Unbounded {};
struct CircularAperture {
  double radius = 0.0;  ///< mm
};
struct AnnularAperture {
  double inner_radius = 0.0;  ///< mm; the surface exists only for inner ≤ r ≤ outer
  double outer_radius = 0.0;  ///< mm
};
struct RectangularAperture {
  double half_width = 0.0;   ///< mm, along local x
  double half_height = 0.0;  ///< mm, along local y
};
using Aperture = std::variant<Unbounded, CircularAperture, AnnularAperture, RectangularAperture>;

struct Surface {
  Shape shape = Plane{};
  Aperture aperture = Unbounded{};
};

/// Vertex curvature c (1/mm); 0 for a plane; an AnamorphicQuadric's mean curvature (c_x + c_y)/2.
double vertex_curvature(const Shape& shape);
/// Largest radial distance (mm) within which the sag is defined in every direction: 1/sqrt((1+k)c²)
/// or +inf.
double sag_domain_radius(const Shape& shape);
/// Whether the shape is rotationally symmetric about its axis (all but AnamorphicQuadric).
bool is_rotational(const Shape& shape);
/// Sag z(r) (mm) at r² = x² + y² (mm²) of a rotational shape. Undefined (NaN) outside the sag domain.
double sag(const Shape& shape, double r2);
/// Sag z(x, y) (mm) of any shape at the local point (x, y) (mm); NaN outside the sag domain.
double sag_at(const Shape& shape, double x, double y);
/// (dz/dr) / r (1/mm) of a rotational shape, finite at r = 0. The unit normal is
/// normalize(−x·s, −y·s, 1).
double sag_slope_over_r(const Shape& shape, double r2);
/// Unit normal at local point (x, y) on the surface, oriented with n_z > 0.
Vec3 surface_normal(const Shape& shape, double x, double y);
bool inside_aperture(const Aperture& aperture, double x, double y);
/// Largest radial distance (mm) an aperture reaches; +inf when unbounded.
double aperture_outer_radius(const Aperture& aperture);

enum class HitStatus { kHit, kMiss, kOutsideAperture, kNoConvergence };

struct SurfaceHit {
  double t = 0.0;  ///< ray parameter, mm
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();  ///< unit, n_z > 0 (see surface_normal)
  bool in_aperture = false;
};

/// Every crossing of the ray with the surface (on its sag branch, inside the sag domain) with t > t_min,
/// whether or not inside the aperture (see SurfaceHit::in_aperture). Aspheres are searched within
/// 1.5 × the aperture's outer radius + 1 mm of the axis (1 m when unbounded) by bracketing and
/// safeguarded Newton; the first two crossings are returned,
/// sorted by t: at most two (a ray starting inside glass sees the far root first).
struct SurfaceCrossings {
  int count = 0;
  std::array<SurfaceHit, 2> hits{};
  bool converged = true;  ///< false when an asphere Newton solve did not reach tolerance
};

/// The Newton tolerance of the asphere solve: the crossing lies within this distance (mm) of the surface.
inline constexpr double kAsphereToleranceMm = 1e-11;

/// Where an even asphere is searched: r ≤ r_lim, z_lo ≤ z ≤ z_hi (mm, surface frame), and between
/// its base conic shifted along z by p_lo and by p_hi (the polynomial's range over r ≤ r_lim). It
/// depends on the shape and aperture only, so callers that intersect one surface many times
/// compute it once.
struct SagBand {
  double r_lim = 0.0, z_lo = 0.0, z_hi = 0.0;
  double p_lo = 0.0, p_hi = 0.0;
};
SagBand asphere_sag_band(const EvenAsphere& shape, const Aperture& aperture);
/// The band for r ≤ r_lim only (mm): for callers that discard crossings outside the aperture (the
/// renderer), a shorter search than asphere_sag_band's.
SagBand asphere_sag_band_within(const EvenAsphere& shape, double r_lim);

/// `band`: the asphere's precomputed SagBand (computed here when null; ignored for other shapes).
/// An asphere is searched for t < t_max only (a shadow segment's end, the nearest hit so far):
/// crossings beyond it may be left out.
SurfaceCrossings intersect_all(const Surface& surface, const Ray& ray_in_surface, double t_min,
                               const SagBand* band = nullptr,
                               double t_max = std::numeric_limits<double>::infinity());

struct HitResult {
  HitStatus status = HitStatus::kMiss;
  SurfaceHit hit;
};

/// The first crossing after t_min. kOutsideAperture when that crossing falls outside the aperture
/// (sequential semantics: the ray is vignetted there).
HitResult intersect(const Surface& surface, const Ray& ray_in_surface, double t_min = 1e-9,
                    const SagBand* band = nullptr);

}  // namespace hmd::optics
