#include "hmd/optics/surface.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "hmd/core/check.hpp"
#include "hmd/core/overloaded.hpp"

namespace hmd::optics {
namespace {

using core::Overloaded;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct ConicParams {
  double c = 0.0;
  double k = 0.0;
  /// The implicit form's quadratic part as a bilinear form: F(p) = form(p, p) − 2 p_z.
  double form(const Vec3& u, const Vec3& v) const {
    return c * (u.x() * v.x() + u.y() * v.y() + (1.0 + k) * u.z() * v.z());
  }
  double axial() const { return (1.0 + k) * c; }  ///< the z² coefficient: the vertex branch has axial·z ≤ 1
  /// −∇F/2, unnormalised (valid up to and beyond the hemisphere's rim).
  Vec3 gradient_normal(const Vec3& p) const {
    return Vec3(-c * p.x(), -c * p.y(), 1.0 - c * (1.0 + k) * p.z());
  }
};

/// The same for an AnamorphicQuadric: F = c_x x² + c_y y² + c_z z² − 2z.
struct AnamorphicForm {
  double cx = 0.0, cy = 0.0, cz = 0.0;
  explicit AnamorphicForm(const AnamorphicQuadric& s)
      : cx(s.curvature_x), cy(s.curvature_y), cz(0.5 * (s.curvature_x + s.curvature_y)) {}
  double form(const Vec3& u, const Vec3& v) const {
    return cx * u.x() * v.x() + cy * u.y() * v.y() + cz * u.z() * v.z();
  }
  double axial() const { return cz; }
  Vec3 gradient_normal(const Vec3& p) const { return Vec3(-cx * p.x(), -cy * p.y(), 1.0 - cz * p.z()); }
  /// z on the vertex branch at (x, y): with q = c_x x² + c_y y², z = q / (1 + sqrt(1 − c_z q)).
  double sag(double x, double y) const {
    const double q = cx * x * x + cy * y * y;
    const double arg = 1.0 - cz * q;
    return arg < 0.0 ? std::numeric_limits<double>::quiet_NaN() : q / (1.0 + std::sqrt(arg));
  }
};

ConicParams base_conic(const Shape& shape) {
  return std::visit(Overloaded{[](const Plane&) { return ConicParams{}; },
                               [](const Sphere& s) {
                                 return ConicParams{s.curvature, 0.0};
                               },
                               [](const Conic& s) {
                                 return ConicParams{s.curvature, s.conic};
                               },
                               [](const EvenAsphere& s) {
                                 return ConicParams{s.curvature, s.conic};
                               },
                               [](const AnamorphicQuadric& s) {
                                 return ConicParams{0.5 * (s.curvature_x + s.curvature_y), 0.0};
                               }},
                    shape);
}

double conic_sag(ConicParams q, double r2) {
  const double arg = 1.0 - (1.0 + q.k) * q.c * q.c * r2;
  if (arg < 0.0) return kNaN;
  return q.c * r2 / (1.0 + std::sqrt(arg));
}

double conic_slope_over_r(ConicParams q, double r2) {
  const double arg = 1.0 - (1.0 + q.k) * q.c * q.c * r2;
  if (arg <= 0.0) return kNaN;
  return q.c / std::sqrt(arg);
}

double polynomial_sag(const EvenAsphere& s, double r2) {
  // Horner in r²: Σ A_n r^n = r⁴ (A4 + r² (A6 + …)).
  double acc = 0.0;
  for (int i = static_cast<int>(s.coefficients.size()) - 1; i >= 0; --i) acc = acc * r2 + s.coefficients[i];
  return acc * r2 * r2;
}

double polynomial_slope_over_r(const EvenAsphere& s, double r2) {
  // d/dr Σ A_n r^n / r = Σ n A_n r^(n−2) = r² Σ n A_n r^(n−4).
  double acc = 0.0;
  for (int i = static_cast<int>(s.coefficients.size()) - 1; i >= 0; --i) {
    const int power = EvenAsphere::kFirstPower + 2 * i;
    acc = acc * r2 + power * s.coefficients[i];
  }
  return acc * r2;
}

/// Normal of a quadric (plane, sphere, conic from F = c(x² + y² + (1+k) z²) − 2z, or an anamorphic
/// quadric): −∇F/2 normalised.
template <class Form>
Vec3 quadric_normal(const Form& q, const Vec3& p) {
  return q.gradient_normal(p).normalized();
}

Vec3 slope_normal(const Shape& shape, const Vec3& p) {
  const double s = sag_slope_over_r(shape, p.x() * p.x() + p.y() * p.y());
  return Vec3(-p.x() * s, -p.y() * s, 1.0).normalized();
}

/// Roots of a quadric form (ConicParams, AnamorphicForm) on its vertex branch (axial · z ≤ 1), t > t_min,
/// sorted.
template <class Form>
int quadric_roots(const Form& q, const Ray& ray, double t_min, std::array<double, 2>& roots) {
  const Vec3& o = ray.origin;
  const Vec3& d = ray.direction;
  const double a = q.form(d, d);
  const double b = 2.0 * (q.form(o, d) - d.z());
  const double cc = q.form(o, o) - 2.0 * o.z();
  std::array<double, 2> candidates{kNaN, kNaN};
  // |a| relative to |b| tiny: the quadratic degenerates to linear (plane, or ray along a paraboloid axis).
  if (std::abs(a) <= 1e-15 * std::abs(b)) {
    if (b != 0.0) candidates[0] = -cc / b;
  } else {
    const double disc = b * b - 4.0 * a * cc;
    if (disc < 0.0) return 0;
    // Numerically stable pair: q = −(b + sign(b)√disc)/2, t1 = q/a, t2 = c/q.
    const double qq = -0.5 * (b + std::copysign(std::sqrt(disc), b));
    candidates[0] = qq / a;
    candidates[1] = qq != 0.0 ? cc / qq : kNaN;
  }
  int n = 0;
  for (double t : candidates) {
    if (!(t > t_min)) continue;
    const double z = o.z() + t * d.z();
    if (q.axial() * z > 1.0) continue;  // the far sheet/half of the quadric is not this surface
    roots[n++] = t;
  }
  if (n == 2 && roots[1] < roots[0]) std::swap(roots[0], roots[1]);
  return n;
}

/// Sag and (dz/dr)/r of an even asphere at r², sharing one square root; false outside the sag domain.
bool asphere_sag_and_slope(const EvenAsphere& s, double r2, double& z, double& slope_over_r) {
  const double arg = 1.0 - (1.0 + s.conic) * s.curvature * s.curvature * r2;
  if (arg <= 0.0) return false;
  const double root = std::sqrt(arg);
  z = s.curvature * r2 / (1.0 + root) + polynomial_sag(s, r2);
  slope_over_r = s.curvature / root + polynomial_slope_over_r(s, r2);
  return true;
}

/// The parameter interval [lo, hi] (clipped to t > t_min) where the ray lies within radius r_lim of
/// the axis and between the planes z = z_lo and z = z_hi; false when empty.
bool clip_to_cylinder_slab(const Ray& ray, double r_lim, double z_lo, double z_hi, double t_min, double& lo,
                           double& hi) {
  const Vec3& o = ray.origin;
  const Vec3& d = ray.direction;
  lo = t_min;
  hi = kInf;
  if (d.z() != 0.0) {
    const double a = (z_lo - o.z()) / d.z(), b = (z_hi - o.z()) / d.z();
    lo = std::max(lo, std::min(a, b));
    hi = std::min(hi, std::max(a, b));
  } else if (o.z() < z_lo || o.z() > z_hi) {
    return false;
  }
  const double a = d.x() * d.x() + d.y() * d.y();
  const double b = 2.0 * (o.x() * d.x() + o.y() * d.y());
  const double c = o.x() * o.x() + o.y() * o.y() - r_lim * r_lim;
  if (a > 0.0) {
    const double disc = b * b - 4.0 * a * c;
    if (disc < 0.0) return false;
    const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
    const double t1 = q / a, t2 = q != 0.0 ? c / q : 0.0;
    lo = std::max(lo, std::min(t1, t2));
    hi = std::min(hi, std::max(t1, t2));
  } else if (c > 0.0) {
    return false;
  }
  return lo < hi && std::isfinite(hi);
}

/// Crossings of an even asphere: the ray is clipped to the cylinder r ≤ r_lim and the slab that bounds
/// the sag there, then to the shell between the base conic shifted by the polynomial's least and
/// greatest value (a crossing has z − conic(r²) = polynomial(r²), so it lies in that shell; the
/// shell's walls are quadrics, met in closed form). Within each stretch of the ray inside the shell
/// g(t) = z(t) − sag(r(t)) is sampled on pieces no longer than 5 % of r_lim (1 to 64 of them), and
/// every sign change is solved by safeguarded Newton (bisection whenever Newton leaves the bracket).
/// Approximation: two crossings closer than one piece (a grazing ray) may be missed; r_lim is 1.5 ×
/// the aperture's outer radius + 1 mm (min(|R|, 100 mm) unbounded), capped by the sag domain.
int asphere_roots(const EvenAsphere& s, const SagBand& band, const Ray& ray, double t_min, double t_max,
                  std::array<double, 2>& roots, bool& converged) {
  const double r_lim = band.r_lim;
  double lo = 0.0, hi = 0.0;
  if (!clip_to_cylinder_slab(ray, r_lim, band.z_lo, band.z_hi, t_min, lo, hi)) return 0;
  hi = std::min(hi, t_max);
  if (!(lo < hi)) return 0;

  // Work from the interval's start so that coordinates stay small whatever the ray's origin.
  const Vec3 o = ray.at(lo);
  const Vec3& d = ray.direction;
  const ConicParams conic{s.curvature, s.conic};
  // The shell: where the walls z = conic(r²) + p cut [0, hi − lo] (on the conic's vertex branch).
  std::array<double, 6> cuts{};
  int n_cuts = 0;
  cuts[n_cuts++] = 0.0;
  for (const double p : {band.p_lo, band.p_hi}) {
    std::array<double, 2> wall{};
    const int k = quadric_roots(conic, Ray{o - Vec3(0.0, 0.0, p), d}, 0.0, wall);
    for (int i = 0; i < k; ++i)
      if (wall[i] < hi - lo) cuts[n_cuts++] = wall[i];
  }
  cuts[n_cuts++] = hi - lo;
  for (int i = 1; i < n_cuts; ++i)  // insertion sort of ≤ 6 values
    for (int j = i; j > 0 && cuts[j] < cuts[j - 1]; --j) std::swap(cuts[j], cuts[j - 1]);
  const auto in_shell = [&](double at) {
    const Vec3 p = o + at * d;
    const double h = p.z() - conic_sag(conic, p.x() * p.x() + p.y() * p.y());
    return !(h < band.p_lo || h > band.p_hi);  // NaN (off the conic's domain) counts as inside
  };

  const auto residual = [&](double at, double& g, double& dg) {
    const Vec3 p = o + at * d;
    double z = 0.0, slope = 0.0;
    if (!asphere_sag_and_slope(s, p.x() * p.x() + p.y() * p.y(), z, slope)) return false;
    g = p.z() - z;
    dg = d.z() - slope * (p.x() * d.x() + p.y() * d.y());
    return true;
  };
  int n = 0;
  // Scans [start, end] (offsets from lo); false when the sag domain ends inside it.
  const auto scan = [&](double start, double end) {
    const double length = end - start;
    const int pieces = std::clamp(static_cast<int>(std::ceil(length / (0.05 * r_lim))), 1, 64);
    double a = start, ga = 0.0, dga = 0.0;
    if (!residual(a, ga, dga)) return false;
    for (int k = 1; k <= pieces && n < 2; ++k) {
      const double b = k == pieces ? end : start + length * k / pieces;
      double gb = 0.0, dgb = 0.0;
      if (!residual(b, gb, dgb)) return false;
      if (ga == 0.0 || (ga < 0.0) != (gb < 0.0)) {
        // Safeguarded Newton in [a, b].
        double x_lo = a, x_hi = b, g_lo = ga;
        double x = ga == 0.0 ? a : a - ga * (b - a) / (gb - ga);  // secant start
        bool done = ga == 0.0;
        for (int iter = 0; iter < 60 && !done; ++iter) {
          double g = 0.0, dg = 0.0;
          residual(x, g, dg);
          if (std::abs(g) <= kAsphereToleranceMm * 1e-2) break;
          if ((g < 0.0) == (g_lo < 0.0)) {
            x_lo = x;
            g_lo = g;
          } else {
            x_hi = x;
          }
          double next = dg != 0.0 ? x - g / dg : 0.5 * (x_lo + x_hi);
          if (!(next > x_lo && next < x_hi)) next = 0.5 * (x_lo + x_hi);
          done = std::abs(next - x) <= 1e-15 * (1.0 + std::abs(x)) || x_hi - x_lo <= 1e-15;
          x = next;
        }
        double g = 0.0, dg = 0.0;
        residual(x, g, dg);
        if (std::abs(g) <= kAsphereToleranceMm && lo + x > t_min && (n == 0 || lo + x > roots[0])) {
          roots[n++] = lo + x;
        } else if (std::abs(g) > kAsphereToleranceMm) {
          converged = false;
        }
      }
      a = b;
      ga = gb;
    }
    return true;
  };
  // Consecutive stretches inside the shell are scanned as one (no root is met twice at a cut).
  for (int i = 0; i + 1 < n_cuts && n < 2;) {
    if (!(cuts[i + 1] > cuts[i]) || !in_shell(0.5 * (cuts[i] + cuts[i + 1]))) {
      ++i;
      continue;
    }
    int j = i + 1;
    while (j + 1 < n_cuts && (!(cuts[j + 1] > cuts[j]) || in_shell(0.5 * (cuts[j] + cuts[j + 1])))) ++j;
    if (!scan(cuts[i], cuts[j])) break;
    i = j;
  }
  return n;
}

}  // namespace

SagBand asphere_sag_band(const EvenAsphere& s, const Aperture& aperture) {
  const double outer = aperture_outer_radius(aperture);
  const double unbounded = s.curvature != 0.0 ? std::min(1.0 / std::abs(s.curvature), 100.0) : 100.0;
  return asphere_sag_band_within(s, std::isfinite(outer) ? 1.5 * outer + 1.0 : unbounded);
}

SagBand asphere_sag_band_within(const EvenAsphere& s, double r_lim) {
  SagBand band;
  band.r_lim = std::min(r_lim, sag_domain_radius(s) * (1.0 - 1e-9));
  // The sag's range over r ≤ r_lim from 17 samples, widened by the largest change between neighbours
  // (a profile cannot leave that band between samples unless it wiggles within one sample step).
  // The polynomial's range likewise (the shell's walls need not be tight, only safe).
  double step_change = 0.0, previous = 0.0, p_change = 0.0, p_previous = 0.0;
  band.z_lo = band.p_lo = kInf;
  band.z_hi = band.p_hi = -kInf;
  for (int i = 0; i <= 16; ++i) {
    const double r = band.r_lim * i / 16.0;
    double z = 0.0, slope = 0.0;
    asphere_sag_and_slope(s, r * r, z, slope);
    const double p = polynomial_sag(s, r * r);
    band.z_lo = std::min(band.z_lo, z);
    band.z_hi = std::max(band.z_hi, z);
    band.p_lo = std::min(band.p_lo, p);
    band.p_hi = std::max(band.p_hi, p);
    if (i > 0) {
      step_change = std::max(step_change, std::abs(z - previous));
      p_change = std::max(p_change, std::abs(p - p_previous));
    }
    previous = z;
    p_previous = p;
  }
  band.z_lo -= step_change + 1e-6;
  band.z_hi += step_change + 1e-6;
  band.p_lo -= p_change + 1e-6;
  band.p_hi += p_change + 1e-6;
  return band;
}

double vertex_curvature(const Shape& shape) {
  return base_conic(shape).c;
}

double sag_domain_radius(const Shape& shape) {
  if (const auto* a = std::get_if<AnamorphicQuadric>(&shape)) {
    // c_z q ≤ 1 with q between c_x r² and c_y r².
    const AnamorphicForm f(*a);
    const double worst = std::max(f.cz * f.cx, f.cz * f.cy);
    return worst > 0.0 ? 1.0 / std::sqrt(worst) : kInf;
  }
  const ConicParams q = base_conic(shape);
  const double a = (1.0 + q.k) * q.c * q.c;
  return a > 0.0 ? 1.0 / std::sqrt(a) : kInf;
}

bool is_rotational(const Shape& shape) {
  return !std::holds_alternative<AnamorphicQuadric>(shape);
}

double sag(const Shape& shape, double r2) {
  HMD_CHECK(is_rotational(shape), "sag(shape, r²) of a shape without rotational symmetry");
  const double base = conic_sag(base_conic(shape), r2);
  if (const auto* asphere = std::get_if<EvenAsphere>(&shape)) return base + polynomial_sag(*asphere, r2);
  return base;
}

double sag_at(const Shape& shape, double x, double y) {
  if (const auto* a = std::get_if<AnamorphicQuadric>(&shape)) return AnamorphicForm(*a).sag(x, y);
  return sag(shape, x * x + y * y);
}

double sag_slope_over_r(const Shape& shape, double r2) {
  HMD_CHECK(is_rotational(shape), "sag_slope_over_r of a shape without rotational symmetry");
  const double base = conic_slope_over_r(base_conic(shape), r2);
  if (const auto* asphere = std::get_if<EvenAsphere>(&shape))
    return base + polynomial_slope_over_r(*asphere, r2);
  return base;
}

Vec3 surface_normal(const Shape& shape, double x, double y) {
  if (const auto* a = std::get_if<AnamorphicQuadric>(&shape)) {
    const AnamorphicForm f(*a);
    return quadric_normal(f, Vec3(x, y, f.sag(x, y)));
  }
  const Vec3 p(x, y, sag(shape, x * x + y * y));
  if (std::holds_alternative<EvenAsphere>(shape)) return slope_normal(shape, p);
  return quadric_normal(base_conic(shape), p);
}

bool inside_aperture(const Aperture& aperture, double x, double y) {
  const double r2 = x * x + y * y;
  return std::visit(Overloaded{[](const Unbounded&) { return true; },
                               [&](const CircularAperture& a) { return r2 <= a.radius * a.radius; },
                               [&](const AnnularAperture& a) {
                                 return r2 >= a.inner_radius * a.inner_radius &&
                                        r2 <= a.outer_radius * a.outer_radius;
                               },
                               [&](const RectangularAperture& a) {
                                 return std::abs(x) <= a.half_width && std::abs(y) <= a.half_height;
                               }},
                    aperture);
}

double aperture_outer_radius(const Aperture& a) {
  return std::visit(
      Overloaded{[](const Unbounded&) { return kInf; }, [](const CircularAperture& c) { return c.radius; },
                 [](const AnnularAperture& c) { return c.outer_radius; },
                 [](const RectangularAperture& c) { return std::hypot(c.half_width, c.half_height); }},
      a);
}

SurfaceCrossings intersect_all(const Surface& surface, const Ray& ray, double t_min, const SagBand* band,
                               double t_max) {
  const Shape& shape = surface.shape;
  SurfaceCrossings out;
  std::array<double, 2> roots{};
  const ConicParams q = base_conic(shape);
  const auto* asphere = std::get_if<EvenAsphere>(&shape);
  const auto* anamorphic = std::get_if<AnamorphicQuadric>(&shape);
  int n = 0;
  if (asphere) {
    const SagBand computed = band ? SagBand{} : asphere_sag_band(*asphere, surface.aperture);
    n = asphere_roots(*asphere, band ? *band : computed, ray, t_min, t_max, roots, out.converged);
  } else if (std::holds_alternative<Plane>(shape)) {
    // z = 0: exact in one division, whatever the origin.
    const double t = -ray.origin.z() / ray.direction.z();
    if (ray.direction.z() != 0.0 && t > t_min) roots[n++] = t;
  } else {
    // Solve from the ray's closest approach to the vertex: a far origin would otherwise make the
    // quadratic's coefficients cancel (1e4 mm away costs ~1e-8 mm).
    const double shift = -ray.origin.dot(ray.direction);
    const Ray near{ray.at(shift), ray.direction};
    n = anamorphic ? quadric_roots(AnamorphicForm(*anamorphic), near, t_min - shift, roots)
                   : quadric_roots(q, near, t_min - shift, roots);
    for (int i = 0; i < n; ++i) roots[i] += shift;
  }
  for (int i = 0; i < n; ++i) {
    SurfaceHit& hit = out.hits[out.count++];
    hit.t = roots[i];
    hit.point = ray.at(roots[i]);
    hit.normal = asphere      ? slope_normal(shape, hit.point)
                 : anamorphic ? quadric_normal(AnamorphicForm(*anamorphic), hit.point)
                              : quadric_normal(q, hit.point);
    hit.in_aperture = inside_aperture(surface.aperture, hit.point.x(), hit.point.y());
  }
  return out;
}

HitResult intersect(const Surface& surface, const Ray& ray, double t_min, const SagBand* band) {
  const SurfaceCrossings crossings = intersect_all(surface, ray, t_min, band);
  HitResult result;
  if (crossings.count == 0) {
    result.status = crossings.converged ? HitStatus::kMiss : HitStatus::kNoConvergence;
    return result;
  }
  result.hit = crossings.hits[0];
  result.status = result.hit.in_aperture ? HitStatus::kHit : HitStatus::kOutsideAperture;
  return result;
}

}  // namespace hmd::optics
