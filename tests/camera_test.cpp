// Camera model: FOV construction, project/unproject round trips, distortion Jacobian.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "hmd/optics/camera.hpp"

namespace hmd::optics {
namespace {

Camera eye_camera() {
  // The paper's eye camera (640×480, 56° diagonal) with a strong, realistic wide-angle distortion.
  Camera c = Camera::from_diagonal_fov(640, 480, 56.0 * std::numbers::pi / 180.0);
  c.cx += 3.7;
  c.cy -= 2.2;
  c.distortion = Distortion{-0.28, 0.09, -0.012, 1.2e-3, -6e-4};
  return c;
}

TEST(Camera, FocalLengthFromDiagonalFov) {
  const Camera c = Camera::from_diagonal_fov(640, 480, 56.0 * std::numbers::pi / 180.0);
  EXPECT_NEAR(c.fx, 400.0 / std::tan(28.0 * std::numbers::pi / 180.0), 1e-12);  // 752.29 px
  EXPECT_EQ(c.fx, c.fy);
  EXPECT_EQ(c.cx, 319.5);  // pixel centres at integers: the centre of a 640-wide image
  EXPECT_EQ(c.cy, 239.5);
  // The image corner's centre-to-edge ray makes half the diagonal FOV with the axis.
  const auto corner = c.unproject(Vec2(-0.5, -0.5));
  ASSERT_TRUE(corner);
  EXPECT_NEAR(std::acos(corner->z()), 28.0 * std::numbers::pi / 180.0, 1e-12);
}

TEST(Camera, ProjectUnprojectRoundTripAcrossTheImage) {
  const Camera c = eye_camera();
  ASSERT_EQ(c.validate(), "");
  double worst = 0.0;
  for (double y = -0.5; y <= c.height - 0.5; y += 12.0) {
    for (double x = -0.5; x <= c.width - 0.5; x += 16.0) {
      const auto dir = c.unproject(Vec2(x, y));
      ASSERT_TRUE(dir) << x << "," << y;
      EXPECT_NEAR(dir->norm(), 1.0, 1e-14);
      const auto back = c.project(37.0 * *dir);
      ASSERT_TRUE(back);
      worst = std::max(worst, (*back - Vec2(x, y)).norm());
    }
  }
  EXPECT_LT(worst, 1e-9) << "worst round-trip error " << worst << " px";
}

TEST(Camera, DistortionJacobianMatchesFiniteDifferences) {
  const Distortion d = eye_camera().distortion;
  const double h = 1e-6;
  for (const Vec2& u : {Vec2(0.1, -0.2), Vec2(-0.35, 0.27), Vec2(0.0, 0.0)}) {
    const Eigen::Matrix2d j = d.jacobian(u);
    for (int k = 0; k < 2; ++k) {
      const Vec2 e = Vec2::Unit(k) * h;
      const Vec2 fd = (d.apply(u + e) - d.apply(u - e)) / (2 * h);
      EXPECT_NEAR((j.col(k) - fd).norm(), 0.0, 1e-9);
    }
  }
}

TEST(Camera, BehindTheCameraAndBadIntrinsics) {
  const Camera c = eye_camera();
  EXPECT_FALSE(c.project(Vec3(0.1, 0.2, -5.0)));
  EXPECT_FALSE(c.project(Vec3(0.1, 0.2, 0.0)));
  Camera bad = c;
  bad.fx = 0.0;
  EXPECT_NE(bad.validate(), "");
  bad = c;
  bad.width = 0;
  EXPECT_NE(bad.validate(), "");
}

TEST(Camera, PixelRayPassesThroughTheProjectedPoint) {
  const Camera c = eye_camera();
  const Vec3 p(4.0, -3.0, 40.0);
  const auto px = c.project(p);
  ASSERT_TRUE(px);
  const auto ray = c.pixel_ray(*px);
  ASSERT_TRUE(ray);
  const Vec3 v = p - ray->origin;
  EXPECT_NEAR((v - v.dot(ray->direction) * ray->direction).norm(), 0.0, 1e-10);
}

}  // namespace
}  // namespace hmd::optics
