// Snell, Fresnel, TIR, the hot-mirror coating and the Henyey–Greenstein scattering lobe.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "hmd/core/random.hpp"
#include "hmd/optics/coating.hpp"
#include "hmd/optics/interaction.hpp"

namespace hmd::optics {
namespace {

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  return Vec3(g(rng), g(rng), g(rng)).normalized();
}

TEST(Interaction, SnellInvariantAndCoplanarity) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> n_dist(1.0, 1.8);
  int refracted = 0;
  for (int i = 0; i < 5000; ++i) {
    const Vec3 n = random_unit(rng);
    const Vec3 d = random_unit(rng);
    const double n1 = n_dist(rng), n2 = n_dist(rng);
    const auto t = refract(d, n, n1, n2);
    const double sin_i = d.cross(n).norm();
    if (!t) {
      EXPECT_GT(n1 * sin_i, n2 * (1.0 - 1e-12));  // TIR only beyond the critical angle
      continue;
    }
    ++refracted;
    EXPECT_NEAR(n1 * d.cross(n).norm(), n2 * t->cross(n).norm(), 1e-12);
    EXPECT_NEAR(t->norm(), 1.0, 1e-14);
    EXPECT_NEAR(t->dot(d.cross(n)), 0.0, 1e-12);  // in the plane of incidence
    EXPECT_GT(t->dot(n) * d.dot(n), 0.0);         // continues to the far side
  }
  EXPECT_GT(refracted, 3000);
}

TEST(Interaction, TotalInternalReflectionExactlyBeyondTheCriticalAngle) {
  const double n1 = 1.5, n2 = 1.0;
  const double critical = std::asin(n2 / n1);
  const Vec3 normal = Vec3::UnitZ();
  for (double delta : {1e-9, 1e-6, 1e-3}) {
    const auto below = [&](double a) { return Vec3(std::sin(a), 0.0, -std::cos(a)); };
    EXPECT_TRUE(refract(below(critical - delta), normal, n1, n2).has_value()) << delta;
    EXPECT_FALSE(refract(below(critical + delta), normal, n1, n2).has_value()) << delta;
    EXPECT_TRUE(fresnel(std::cos(critical + delta), n1, n2).total_internal_reflection);
    EXPECT_FALSE(fresnel(std::cos(critical - delta), n1, n2).total_internal_reflection);
  }
}

TEST(Interaction, FresnelEnergyConservation) {
  for (double n2 : {1.0, 1.336, 1.49, 2.4}) {
    for (double angle = 0.0; angle < 0.5 * std::numbers::pi; angle += 0.01) {
      for (double n1 : {1.0, 1.376}) {
        const Fresnel f = fresnel(std::cos(angle), n1, n2);
        if (f.total_internal_reflection) continue;
        EXPECT_NEAR(f.Rs + f.Ts, 1.0, 1e-12);
        EXPECT_NEAR(f.Rp + f.Tp, 1.0, 1e-12);
        EXPECT_NEAR(f.R() + f.T(), 1.0, 1e-12);
      }
    }
  }
}

TEST(Interaction, FresnelGoldenValues) {
  EXPECT_NEAR(fresnel(1.0, 1.0, 1.5).R(), 0.04, 1e-15);  // ((n1 − n2)/(n1 + n2))²
  const double brewster = std::atan(1.5);
  EXPECT_NEAR(fresnel(std::cos(brewster), 1.0, 1.5).Rp, 0.0, 1e-15);
  // Cornea in air at normal incidence (the glint's strength): (0.376 / 2.376)² = 0.0250428.
  EXPECT_NEAR(fresnel(1.0, 1.0, 1.376).R(), 0.0250428, 1e-7);
  // Grazing incidence reflects everything.
  EXPECT_NEAR(fresnel(0.0, 1.0, 1.5).R(), 1.0, 1e-12);
}

TEST(Interaction, ReflectionPreservesTheAngle) {
  std::mt19937_64 rng(3);
  for (int i = 0; i < 1000; ++i) {
    const Vec3 n = random_unit(rng), d = random_unit(rng);
    const Vec3 r = reflect(d, n);
    EXPECT_NEAR(r.norm(), 1.0, 1e-14);
    EXPECT_NEAR(r.dot(n), -d.dot(n), 1e-14);
    EXPECT_NEAR((r - d).cross(n).norm(), 0.0, 1e-14);
  }
}

TEST(HotMirror, PassesVisibleReflectsInfrared) {
  const HotMirrorCoating m;
  ASSERT_EQ(m.validate(), "");
  for (double nm : {450.0, 560.0, 650.0, 700.0, 715.0}) {
    EXPECT_LT(m.reflectance(nm, 0.0), 0.05) << nm;
    EXPECT_GT(m.transmittance(nm, 0.0), 0.9) << nm;
  }
  for (double nm : {735.0, 830.0, 950.0}) {
    EXPECT_GT(m.reflectance(nm, 0.0), 0.95) << nm;
    EXPECT_LT(m.transmittance(nm, 0.0), 0.01) << nm;
  }
  // Paper: reflects > 730 nm, transmits < 720 nm.
  EXPECT_LT(m.reflectance(720.0, 0.0), 0.05);
  EXPECT_GT(m.reflectance(730.0, 0.0), 0.9);
}

TEST(HotMirror, EdgeShiftsBlueWithAngleAndEnergyNeverGrows) {
  const HotMirrorCoating m;
  const double deg = std::numbers::pi / 180.0;
  EXPECT_NEAR(m.edge_at(0.0), 725.0, 1e-12);
  EXPECT_NEAR(m.edge_at(45 * deg), 725.0 * std::sqrt(1.0 - 0.5 / (1.8 * 1.8)), 1e-9);
  // 700 nm: transmitted at normal incidence, reflected at 45° (edge ≈ 667 nm there).
  EXPECT_LT(m.reflectance(700.0, 0.0), 0.01);
  EXPECT_GT(m.reflectance(700.0, 45 * deg), 0.9);
  for (double nm = 400.0; nm <= 1000.0; nm += 5.0)
    for (double a = 0.0; a < 80.0; a += 5.0) {
      const double r = m.reflectance(nm, a * deg), t = m.transmittance(nm, a * deg);
      EXPECT_GE(r, 0.0);
      EXPECT_GE(t, 0.0);
      EXPECT_LE(r + t, 1.0);
    }
  HotMirrorCoating bad;
  bad.max_reflectance = 1.2;
  EXPECT_NE(bad.validate(), "");
}

TEST(Interaction, HenyeyGreensteinIsNormalisedHasMeanCosineGAndItsSamplerDrawsIt) {
  // Quadrature (Simpson, 20 000 intervals in cos θ): ∫p dΩ = 1 and ∫cos θ p dΩ = g to 1e-6; the
  // second Legendre moment is g², so E[cos²θ] = (1 + 2g²)/3.
  for (const double g : {0.0, 0.5, 0.8, -0.3}) {
    const int n = 20000;
    double norm = 0.0, mean = 0.0, second = 0.0;
    for (int i = 0; i <= n; ++i) {
      const double mu = -1.0 + 2.0 * i / n, w = (i == 0 || i == n ? 1.0
                                                 : i % 2          ? 4.0
                                                                  : 2.0) *
                                                (2.0 / n) / 3.0;
      const double p = 2.0 * std::numbers::pi * henyey_greenstein(mu, g) * w;
      norm += p;
      mean += mu * p;
      second += mu * mu * p;
    }
    EXPECT_NEAR(norm, 1.0, 1e-6) << g;
    EXPECT_NEAR(mean, g, 1e-6) << g;
    EXPECT_NEAR(second, (1.0 + 2.0 * g * g) / 3.0, 1e-6) << g;
  }
  // Four million draws round a tilted axis, g = 0.8: the mean cosine within 4σ of g (σ = √(0.12/N) =
  // 1.7e-4), the share beyond the axis's horizon within 4σ of the lobe's
  // (1 − g²)/(2g) · (1/√(1 + g²) − 1/(1 + g)) = 0.05071 (binomial σ = 1.1e-4), every draw a unit
  // vector, and no side preferred round the axis (the mean of the perpendicular part within 4σ of 0).
  const double g = 0.8;
  const Vec3 axis = Vec3(0.3, -0.5, 0.8).normalized();
  Vec3 u, v;
  orthonormal_basis(axis, u, v);
  core::Rng rng(7, 11);
  const int n = 4000000;
  double mean = 0.0, side = 0.0;
  int behind = 0;
  for (int i = 0; i < n; ++i) {
    const double a = rng.uniform(), b = rng.uniform();
    const Vec3 d = sample_henyey_greenstein(axis, g, a, b);
    ASSERT_NEAR(d.norm(), 1.0, 1e-12);
    mean += d.dot(axis);
    side += d.dot(u);
    behind += d.dot(axis) < 0.0;
  }
  mean /= n;
  side /= n;
  const double share = static_cast<double>(behind) / n;
  const double expected = (1.0 - g * g) / (2.0 * g) * (1.0 / std::sqrt(1.0 + g * g) - 1.0 / (1.0 + g));
  std::printf("Henyey-Greenstein g 0.8: mean cosine %.5f, beyond the horizon %.5f (expected %.5f)\n", mean,
              share, expected);
  EXPECT_NEAR(mean, g, 4.0 * std::sqrt(0.12 / n));
  EXPECT_NEAR(share, expected, 4.0 * std::sqrt(expected * (1.0 - expected) / n));
  // E[(d·u)²] = (1 − E[cos²θ]) / 2 = 0.12.
  EXPECT_NEAR(side, 0.0, 4.0 * std::sqrt(0.12 / n));
}

}  // namespace
}  // namespace hmd::optics
