// Ellipse fitting: exact recovery, noise, degenerate input.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "hmd/optics/ellipse.hpp"

namespace hmd::optics {
namespace {

TEST(Ellipse, RecoversAnExactEllipse) {
  for (double angle : {0.0, 0.3, -1.2, 1.5707963267948966}) {
    Ellipse truth{Vec2(317.25, 241.5), 41.0, 23.5, angle};
    std::vector<Vec2> points;
    for (int k = 0; k < 64; ++k) points.push_back(truth.point_at(2 * std::numbers::pi * k / 64));
    const auto fit = fit_ellipse(points);
    ASSERT_TRUE(fit);
    EXPECT_NEAR((fit->center - truth.center).norm(), 0.0, 1e-9);
    EXPECT_NEAR(fit->semi_major, truth.semi_major, 1e-9);
    EXPECT_NEAR(fit->semi_minor, truth.semi_minor, 1e-9);
    // The same axis, whichever way round (angles are defined modulo π).
    EXPECT_NEAR(std::sin(2 * (fit->angle - truth.angle)), 0.0, 1e-9);
    EXPECT_NEAR(std::cos(2 * (fit->angle - truth.angle)), 1.0, 1e-9);
  }
}

TEST(Ellipse, ArcAndNoise) {
  // Half the contour with 0.1 px noise still gives the centre to a fraction of a pixel.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.1);
  Ellipse truth{Vec2(100, 80), 30, 20, 0.4};
  std::vector<Vec2> points;
  for (int k = 0; k < 100; ++k)
    points.push_back(truth.point_at(std::numbers::pi * k / 100) + Vec2(noise(rng), noise(rng)));
  const auto fit = fit_ellipse(points);
  ASSERT_TRUE(fit);
  EXPECT_LT((fit->center - truth.center).norm(), 0.5);
  EXPECT_NEAR(fit->semi_major, 30, 0.5);
}

TEST(Ellipse, DegenerateInputIsReportedNotFitted) {
  EXPECT_FALSE(fit_ellipse({Vec2(0, 0), Vec2(1, 1), Vec2(2, 2), Vec2(3, 3)}));
  std::vector<Vec2> line;
  for (int k = 0; k < 20; ++k) line.push_back(Vec2(k, 2 * k + 1));
  EXPECT_FALSE(fit_ellipse(line));
  std::vector<Vec2> same(10, Vec2(3, 4));
  EXPECT_FALSE(fit_ellipse(same));
}

}  // namespace
}  // namespace hmd::optics
