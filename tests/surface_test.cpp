// Surfaces: exact intersections against brute-force root bracketing, sag/normal against finite
// differences, apertures and misses.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "hmd/optics/surface.hpp"

namespace hmd::optics {
namespace {

struct NamedShape {
  const char* name;
  Shape shape;
};

std::vector<NamedShape> test_shapes() {
  EvenAsphere asphere;
  asphere.curvature = 1.0 / 9.0;
  asphere.conic = -1.2;
  asphere.coefficients = {-3e-4, 2e-6, -1e-8, 0, 0, 0, 0};
  return {{"plane", Plane{}},
          {"sphere", Sphere{1.0 / 7.8}},
          {"concave sphere", Sphere{-1.0 / 10.0}},
          {"prolate conic", Conic{1.0 / 7.72, -0.26}},
          {"hyperboloid", Conic{1.0 / 10.2, -3.1316}},
          {"oblate conic", Conic{1.0 / 8.0, 0.5}},
          {"even asphere", asphere}};
}

/// The first two t in (t_min, t_max] where the ray crosses the sag graph, by scanning g(t) = z − sag
/// and bisecting each sign change to 1e-14 mm.
/// Only r ≤ r_max counts (intersect_all searches aspheres within 1.5 × the aperture + 1 mm).
std::vector<double> brute_force_roots(const Shape& shape, const Ray& ray, double t_min, double t_max,
                                      double r_max = INFINITY) {
  std::vector<double> roots;
  const auto g = [&](double t) {
    const Vec3 p = ray.at(t);
    const double r2 = p.x() * p.x() + p.y() * p.y();
    return r2 <= r_max * r_max ? p.z() - sag(shape, r2) : NAN;
  };
  const int steps = 200000;
  double t_prev = t_min, g_prev = g(t_min);
  for (int i = 1; i <= steps; ++i) {
    const double t = t_min + (t_max - t_min) * i / steps;
    const double gt = g(t);
    if (std::isfinite(g_prev) && std::isfinite(gt) && (g_prev == 0.0 || (g_prev < 0) != (gt < 0))) {
      double lo = t_prev, hi = t, glo = g_prev;
      for (int it = 0; it < 200 && hi - lo > 1e-15 * (1.0 + std::abs(lo)); ++it) {
        const double mid = 0.5 * (lo + hi);
        const double gm = g(mid);
        if ((gm < 0) == (glo < 0)) {
          lo = mid;
          glo = gm;
        } else {
          hi = mid;
        }
      }
      roots.push_back(0.5 * (lo + hi));
      if (roots.size() == 2) return roots;
    }
    t_prev = t;
    g_prev = gt;
  }
  return roots;
}

TEST(Surface, IntersectionsMatchBruteForceRootBracketing) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const NamedShape& s : test_shapes()) {
    int hits = 0, two_roots = 0;
    for (int trial = 0; trial < 60; ++trial) {
      // Rays from in front of the vertex (or from behind, "inside the glass") towards the central 4 mm.
      const bool from_inside = trial % 3 == 0;
      Ray ray;
      ray.origin = Vec3(4.0 * u(rng), 4.0 * u(rng), from_inside ? 6.0 + 2.0 * u(rng) : -8.0 + 2.0 * u(rng));
      // Every fifth ray runs across the axis (it may cross a curved surface twice).
      const Vec3 aim = trial % 5 == 1 ? Vec3(-ray.origin.x(), -ray.origin.y(), ray.origin.z() + 4.0 * u(rng))
                                      : Vec3(3.0 * u(rng), 3.0 * u(rng), 0.0);
      ray.direction = (aim - ray.origin).normalized();
      // Aspheres are defined over their aperture (searched to 1.5 × 6 + 1 mm); quadrics are unbounded.
      const bool asphere = std::holds_alternative<EvenAsphere>(s.shape);
      const Aperture aperture = asphere ? Aperture{CircularAperture{6.0}} : Aperture{Unbounded{}};
      const std::vector<double> expected =
          brute_force_roots(s.shape, ray, 1e-9, 25.0, asphere ? 10.0 : INFINITY);
      const SurfaceCrossings got = intersect_all(Surface{s.shape, aperture}, ray, 1e-9);
      ASSERT_TRUE(got.converged) << s.name;
      // Both crossings, where the ray meets the surface twice within the scanned range (t ≤ 25 mm).
      int in_range = 0;
      for (int k = 0; k < got.count; ++k) in_range += got.hits[k].t <= 25.0;
      ASSERT_EQ(in_range, static_cast<int>(expected.size())) << s.name << " trial " << trial;
      for (size_t k = 0; k < expected.size(); ++k) {
        EXPECT_NEAR(got.hits[k].t, expected[k], 1e-9) << s.name << " trial " << trial << " root " << k;
        const Vec3 p = got.hits[k].point;
        EXPECT_LE(std::abs(p.z() - sag(s.shape, p.x() * p.x() + p.y() * p.y())), kAsphereToleranceMm)
            << s.name;
        EXPECT_EQ(got.hits[k].in_aperture, inside_aperture(aperture, p.x(), p.y()));
        two_roots += k == 1;
      }
      hits += !expected.empty();
    }
    EXPECT_GT(hits, 30) << s.name << ": too few rays reached the surface to test it";
    // Closed quadrics (sphere, ellipsoids) are crossed twice by chords: make sure some ray tested that.
    const double conic_k = std::holds_alternative<Conic>(s.shape) ? std::get<Conic>(s.shape).conic : 0.0;
    if (!std::holds_alternative<Plane>(s.shape) && !std::holds_alternative<EvenAsphere>(s.shape) &&
        conic_k > -1.0) {
      EXPECT_GT(two_roots, 0) << s.name << ": no ray tested the second root";
    }
  }
}

TEST(Surface, FarOriginsLoseNoPrecision) {
  // The same line started 10 m away and 10 mm away must give the same crossing.
  for (const NamedShape& s : test_shapes()) {
    const Surface surface{s.shape, CircularAperture{5.0}};
    const Vec3 dir = Vec3(0.0004, 0.0003, 1.0).normalized();
    const Ray far{Vec3(1.0, 0.5, 0.0) - 1e4 * dir, dir};
    const Ray near{Vec3(1.0, 0.5, 0.0) - 10.0 * dir, dir};
    const HitResult a = intersect(surface, far), b = intersect(surface, near);
    ASSERT_EQ(a.status, HitStatus::kHit) << s.name;
    ASSERT_EQ(b.status, HitStatus::kHit) << s.name;
    EXPECT_LT((a.hit.point - b.hit.point).norm(), 1e-9) << s.name;
  }
}

TEST(Surface, AsphereRootWhoseBaseConicRootLiesFarOut) {
  // A paraboloid with a strong A4: a ray parallel to the vertex plane at z = 16.07 meets the
  // asphere at r ≈ 15 mm, inside the 18 mm aperture, while the base paraboloid reaches that height
  // only at r ≈ 30 mm.
  EvenAsphere a;
  a.curvature = 1.0 / 28.0;
  a.conic = -1.0;
  a.coefficients[0] = 2.38e-4;
  const Surface surface{a, CircularAperture{18.0}};
  const Ray ray{Vec3(-50.0, 0.0, 16.07), Vec3::UnitX()};
  const std::vector<double> expected = brute_force_roots(a, ray, 0.0, 100.0);
  ASSERT_EQ(expected.size(), 2u);
  const HitResult hit = intersect(surface, ray);
  ASSERT_EQ(hit.status, HitStatus::kHit);
  EXPECT_NEAR(hit.hit.t, expected[0], 1e-9);
  EXPECT_NEAR(std::abs(hit.hit.point.x()), 15.0, 0.1);
}

TEST(Surface, SecondRootOfASphereIsTheFarCrossing) {
  // A ray along the axis of a sphere of radius 10 with the full ball inside the sag domain only on
  // the vertex hemisphere: exactly one crossing (the far pole is on the other hemisphere).
  const Surface sphere{Sphere{0.1}, Unbounded{}};
  const SurfaceCrossings axial = intersect_all(sphere, Ray{Vec3(0, 0, -5), Vec3::UnitZ()}, 0.0);
  ASSERT_EQ(axial.count, 1);
  EXPECT_NEAR(axial.hits[0].t, 5.0, 1e-12);
  // A ray crossing the vertex hemisphere twice, below the centre plane z = 10.
  const Ray chord{Vec3(-20, 0, 5), Vec3::UnitX()};
  const SurfaceCrossings both = intersect_all(sphere, chord, 0.0);
  ASSERT_EQ(both.count, 2);
  const double half = std::sqrt(100.0 - 25.0);  // |x| where z = 5 meets the sphere centred at z = 10
  EXPECT_NEAR(both.hits[0].t, 20.0 - half, 1e-12);
  EXPECT_NEAR(both.hits[1].t, 20.0 + half, 1e-12);
  // Starting between the two crossings ("inside the glass") the far one comes first.
  const SurfaceCrossings inside = intersect_all(sphere, Ray{Vec3(0, 0, 5), Vec3::UnitX()}, 0.0);
  ASSERT_EQ(inside.count, 1);
  EXPECT_NEAR(inside.hits[0].t, half, 1e-12);
}

TEST(Surface, NormalsMatchFiniteDifferencesOfTheSag) {
  const double h = 1e-5;  // central differences: truncation error ~ h² · sag''' ≈ 1e-10
  for (const NamedShape& s : test_shapes()) {
    for (double x : {0.0, 0.7, -2.1, 3.3}) {
      for (double y : {0.0, 1.1, -2.6}) {
        const auto z = [&](double px, double py) { return sag(s.shape, px * px + py * py); };
        const double dzdx = (z(x + h, y) - z(x - h, y)) / (2 * h);
        const double dzdy = (z(x, y + h) - z(x, y - h)) / (2 * h);
        const Vec3 expected = Vec3(-dzdx, -dzdy, 1.0).normalized();
        const Vec3 normal = surface_normal(s.shape, x, y);
        EXPECT_NEAR((normal - expected).norm(), 0.0, 1e-8) << s.name << " at " << x << "," << y;
        EXPECT_NEAR(normal.norm(), 1.0, 1e-14);
        // The slope helper is d(sag)/dr / r.
        const double r = std::hypot(x, y);
        if (r > 0.5) {
          const double dr = (sag(s.shape, (r + h) * (r + h)) - sag(s.shape, (r - h) * (r - h))) / (2 * h);
          EXPECT_NEAR(sag_slope_over_r(s.shape, r * r) * r, dr, 1e-8) << s.name;
        }
      }
    }
  }
}

TEST(Surface, AsphereSagIsConicPlusPolynomial) {
  EvenAsphere a;
  a.curvature = 0.05;
  a.conic = -1.0;
  a.coefficients[0] = 1e-5;   // A4
  a.coefficients[1] = -2e-8;  // A6
  const double r = 6.0;
  // Paraboloid: c r² / 2 exactly.
  EXPECT_NEAR(sag(a, r * r), 0.05 * 36.0 / 2.0 + 1e-5 * std::pow(r, 4) - 2e-8 * std::pow(r, 6), 1e-14);
  EXPECT_EQ(a.coefficient(6), -2e-8);
}

TEST(Surface, AperturesClipHits) {
  const Ray ray{Vec3(3.0, 0.0, -5.0), Vec3::UnitZ()};
  EXPECT_EQ(intersect(Surface{Plane{}, CircularAperture{2.0}}, ray).status, HitStatus::kOutsideAperture);
  EXPECT_EQ(intersect(Surface{Plane{}, CircularAperture{3.5}}, ray).status, HitStatus::kHit);
  EXPECT_EQ(intersect(Surface{Plane{}, AnnularAperture{2.0, 4.0}}, ray).status, HitStatus::kHit);
  EXPECT_EQ(intersect(Surface{Plane{}, AnnularAperture{3.5, 4.0}}, ray).status, HitStatus::kOutsideAperture);
  EXPECT_EQ(intersect(Surface{Plane{}, RectangularAperture{3.5, 0.5}}, ray).status, HitStatus::kHit);
  EXPECT_EQ(intersect(Surface{Plane{}, RectangularAperture{2.5, 9.0}}, ray).status,
            HitStatus::kOutsideAperture);
}

TEST(Surface, MissesAreReported) {
  // Parallel to a plane; past a sphere; beyond a conic's sag domain.
  EXPECT_EQ(intersect(Surface{Plane{}, Unbounded{}}, Ray{Vec3(0, 0, -1), Vec3::UnitX()}).status,
            HitStatus::kMiss);
  EXPECT_EQ(intersect(Surface{Sphere{0.1}, Unbounded{}}, Ray{Vec3(0, 20, -5), Vec3::UnitZ()}).status,
            HitStatus::kMiss);
  EXPECT_EQ(intersect(Surface{Plane{}, Unbounded{}}, Ray{Vec3(0, 0, 1), Vec3::UnitZ()}).status,
            HitStatus::kMiss);
  EXPECT_DOUBLE_EQ(sag_domain_radius(Sphere{0.1}), 10.0);
  EXPECT_TRUE(std::isinf(sag_domain_radius(Conic{0.1, -1.0})));
  EXPECT_TRUE(std::isnan(sag(Sphere{0.1}, 101.0)));
}

}  // namespace
}  // namespace hmd::optics
