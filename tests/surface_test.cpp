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

/// The first t in (t_min, t_max] where the ray crosses the sag graph, by scanning g(t) = z − sag and
/// bisecting each sign change to 1e-14 mm; NaN when there is none.
double brute_force_first_root(const Shape& shape, const Ray& ray, double t_min, double t_max) {
  const auto g = [&](double t) {
    const Vec3 p = ray.at(t);
    return p.z() - sag(shape, p.x() * p.x() + p.y() * p.y());
  };
  const int steps = 200000;
  double t_prev = t_min, g_prev = g(t_min);
  for (int i = 1; i <= steps; ++i) {
    const double t = t_min + (t_max - t_min) * i / steps;
    const double gt = g(t);
    if (std::isfinite(g_prev) && std::isfinite(gt) && (g_prev == 0.0 || (g_prev < 0) != (gt < 0))) {
      double lo = t_prev, hi = t, glo = g_prev;
      while (hi - lo > 1e-14) {
        const double mid = 0.5 * (lo + hi);
        const double gm = g(mid);
        if ((gm < 0) == (glo < 0)) {
          lo = mid;
          glo = gm;
        } else {
          hi = mid;
        }
      }
      return 0.5 * (lo + hi);
    }
    t_prev = t;
    g_prev = gt;
  }
  return NAN;
}

TEST(Surface, IntersectionsMatchBruteForceRootBracketing) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const NamedShape& s : test_shapes()) {
    int hits = 0;
    for (int trial = 0; trial < 60; ++trial) {
      // Rays from in front of the vertex (or from behind, "inside the glass") towards the central 4 mm.
      const bool from_inside = trial % 3 == 0;
      Ray ray;
      ray.origin = Vec3(4.0 * u(rng), 4.0 * u(rng), from_inside ? 6.0 + 2.0 * u(rng) : -8.0 + 2.0 * u(rng));
      const Vec3 aim(3.0 * u(rng), 3.0 * u(rng), 0.0);
      ray.direction = (aim - ray.origin).normalized();
      const double expected = brute_force_first_root(s.shape, ray, 1e-9, 25.0);
      const SurfaceCrossings got = intersect_all(Surface{s.shape, Unbounded{}}, ray, 1e-9);
      ASSERT_TRUE(got.converged) << s.name;
      if (std::isnan(expected)) {
        EXPECT_EQ(got.count, 0) << s.name << " trial " << trial;
        continue;
      }
      ASSERT_GE(got.count, 1) << s.name << " trial " << trial;
      EXPECT_NEAR(got.hits[0].t, expected, 1e-9) << s.name << " trial " << trial;
      const Vec3 p = got.hits[0].point;
      EXPECT_LE(std::abs(p.z() - sag(s.shape, p.x() * p.x() + p.y() * p.y())), kAsphereToleranceMm) << s.name;
      ++hits;
    }
    EXPECT_GT(hits, 30) << s.name << ": too few rays reached the surface to test it";
  }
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
