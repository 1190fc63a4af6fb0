#include "hmd/optics/surface.hpp"

#include <cmath>
#include <limits>

namespace hmd::optics {
namespace {

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct ConicParams {
  double c = 0.0;
  double k = 0.0;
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

/// Normal of a plane/sphere/conic from the implicit form F = c(x² + y² + (1+k) z²) − 2z:
/// −∇F/2 = (−c x, −c y, 1 − c(1+k) z), valid up to and beyond the hemisphere's rim.
Vec3 quadric_normal(ConicParams q, const Vec3& p) {
  return Vec3(-q.c * p.x(), -q.c * p.y(), 1.0 - q.c * (1.0 + q.k) * p.z()).normalized();
}

Vec3 slope_normal(const Shape& shape, const Vec3& p) {
  const double s = sag_slope_over_r(shape, p.x() * p.x() + p.y() * p.y());
  return Vec3(-p.x() * s, -p.y() * s, 1.0).normalized();
}

/// Roots of the base quadric on its vertex branch ((1+k) c z ≤ 1), t > t_min, sorted.
int quadric_roots(ConicParams q, const Ray& ray, double t_min, std::array<double, 2>& roots) {
  const Vec3& o = ray.origin;
  const Vec3& d = ray.direction;
  const double kz = 1.0 + q.k;
  const double a = q.c * (d.x() * d.x() + d.y() * d.y() + kz * d.z() * d.z());
  const double b = 2.0 * (q.c * (o.x() * d.x() + o.y() * d.y() + kz * o.z() * d.z()) - d.z());
  const double cc = q.c * (o.x() * o.x() + o.y() * o.y() + kz * o.z() * o.z()) - 2.0 * o.z();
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
    if (kz * q.c * z > 1.0) continue;  // the far sheet/half of the quadric is not this surface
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

/// Newton on g(t) = z(t) − sag(r²(t)) from `t`. Returns false without convergence.
bool newton_asphere(const EvenAsphere& s, const Ray& ray, double& t) {
  const Vec3& o = ray.origin;
  const Vec3& d = ray.direction;
  const auto residual = [&](double at, double& g, double& dg) {
    const Vec3 p = o + at * d;
    double z = 0.0, slope = 0.0;
    if (!asphere_sag_and_slope(s, p.x() * p.x() + p.y() * p.y(), z, slope)) return false;
    g = p.z() - z;
    dg = d.z() - slope * (p.x() * d.x() + p.y() * d.y());
    return true;
  };
  double g = 0.0, dg = 0.0;
  if (!residual(t, g, dg)) return false;
  for (int iter = 0; iter < 30; ++iter) {
    // The vertical residual |g| bounds the distance to the surface.
    if (std::abs(g) <= kAsphereToleranceMm * 1e-2) return true;
    if (dg == 0.0 || !std::isfinite(dg)) return false;
    double step = g / dg;
    double g_next = 0.0, dg_next = 0.0;
    int halvings = 0;
    while (!residual(t - step, g_next, dg_next)) {  // backtrack into the sag domain
      if (++halvings > 40) return false;
      step *= 0.5;
    }
    t -= step;
    g = g_next;
    dg = dg_next;
    if (std::abs(step) <= kAsphereToleranceMm * 1e-3) return std::abs(g) <= kAsphereToleranceMm;
  }
  return false;
}

}  // namespace

const char* to_string(HitStatus status) {
  switch (status) {
    case HitStatus::kHit:
      return "hit";
    case HitStatus::kMiss:
      return "miss";
    case HitStatus::kOutsideAperture:
      return "outside aperture";
    case HitStatus::kNoConvergence:
      return "no convergence";
  }
  return "?";
}

double vertex_curvature(const Shape& shape) {
  return base_conic(shape).c;
}

double sag_domain_radius(const Shape& shape) {
  const ConicParams q = base_conic(shape);
  const double a = (1.0 + q.k) * q.c * q.c;
  return a > 0.0 ? 1.0 / std::sqrt(a) : kInf;
}

double sag(const Shape& shape, double r2) {
  const double base = conic_sag(base_conic(shape), r2);
  if (const auto* asphere = std::get_if<EvenAsphere>(&shape)) return base + polynomial_sag(*asphere, r2);
  return base;
}

double sag_slope_over_r(const Shape& shape, double r2) {
  const double base = conic_slope_over_r(base_conic(shape), r2);
  if (const auto* asphere = std::get_if<EvenAsphere>(&shape))
    return base + polynomial_slope_over_r(*asphere, r2);
  return base;
}

Vec3 surface_normal(const Shape& shape, double x, double y) {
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

SurfaceCrossings intersect_all(const Surface& surface, const Ray& ray, double t_min) {
  const Shape& shape = surface.shape;
  SurfaceCrossings out;
  std::array<double, 2> roots{};
  const ConicParams q = base_conic(shape);
  const auto* asphere = std::get_if<EvenAsphere>(&shape);
  int n = quadric_roots(q, ray, t_min, roots);
  if (asphere) {
    // Seed Newton from the base conic's roots (or the vertex plane when the conic is missed).
    if (n == 0) {
      if (ray.direction.z() == 0.0) return out;
      roots[0] = -ray.origin.z() / ray.direction.z();
      n = 1;
    }
    const double seed_limit = 1.5 * aperture_outer_radius(surface.aperture) + 1.0;
    int kept = 0;
    for (int i = 0; i < n; ++i) {
      double t = roots[i];
      const Vec3 seed = ray.at(t);
      if (std::hypot(seed.x(), seed.y()) > seed_limit) continue;
      if (!newton_asphere(*asphere, ray, t)) {
        out.converged = false;
        continue;
      }
      if (!(t > t_min)) continue;
      if (kept == 1 && std::abs(t - roots[0]) <= 1e-9) continue;  // both seeds found the same root
      roots[kept++] = t;
    }
    n = kept;
    if (n == 2 && roots[1] < roots[0]) std::swap(roots[0], roots[1]);
  }
  for (int i = 0; i < n; ++i) {
    SurfaceHit& hit = out.hits[out.count++];
    hit.t = roots[i];
    hit.point = ray.at(roots[i]);
    hit.normal = asphere ? slope_normal(shape, hit.point) : quadric_normal(q, hit.point);
    hit.in_aperture = inside_aperture(surface.aperture, hit.point.x(), hit.point.y());
  }
  return out;
}

HitResult intersect(const Surface& surface, const Ray& ray, double t_min) {
  const SurfaceCrossings crossings = intersect_all(surface, ray, t_min);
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
