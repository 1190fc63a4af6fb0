#include "hmd/optics/camera.hpp"

#include <cmath>

namespace hmd::optics {

Vec2 Distortion::apply(const Vec2& u) const {
  const double x = u.x(), y = u.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
          y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
}

Eigen::Matrix2d Distortion::jacobian(const Vec2& u) const {
  const double x = u.x(), y = u.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double dradial_dr2 = k1 + r2 * (2.0 * k2 + 3.0 * r2 * k3);
  Eigen::Matrix2d j;
  j(0, 0) = radial + 2.0 * x * x * dradial_dr2 + 2.0 * p1 * y + 6.0 * p2 * x;
  j(0, 1) = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
  j(1, 0) = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
  j(1, 1) = radial + 2.0 * y * y * dradial_dr2 + 6.0 * p1 * y + 2.0 * p2 * x;
  return j;
}

std::optional<Vec2> Distortion::invert(const Vec2& d) const {
  Vec2 u = d;  // the distortion is small near the centre: start from the distorted point
  for (int iter = 0; iter < 50; ++iter) {
    const Vec2 residual = apply(u) - d;
    if (residual.norm() <= 1e-15) return u;
    const Eigen::Matrix2d j = jacobian(u);
    if (std::abs(j.determinant()) < 1e-12) return std::nullopt;
    u -= j.partialPivLu().solve(residual);
    if (!u.allFinite()) return std::nullopt;
  }
  return (apply(u) - d).norm() <= 1e-15 ? std::optional<Vec2>(u) : std::nullopt;
}

Camera Camera::from_diagonal_fov(int width, int height, double diagonal_fov_rad) {
  Camera c;
  c.width = width;
  c.height = height;
  const double half_diagonal_px = 0.5 * std::hypot(double(width), double(height));
  c.fx = c.fy = half_diagonal_px / std::tan(0.5 * diagonal_fov_rad);
  c.cx = 0.5 * (width - 1);
  c.cy = 0.5 * (height - 1);
  return c;
}

std::string Camera::validate() const {
  if (width <= 0 || height <= 0) return "resolution must be positive";
  if (!(fx > 0.0) || !(fy > 0.0)) return "focal lengths fx, fy must be > 0 px";
  if (!std::isfinite(cx) || !std::isfinite(cy)) return "principal point must be finite";
  for (double k : {distortion.k1, distortion.k2, distortion.k3, distortion.p1, distortion.p2})
    if (!std::isfinite(k)) return "distortion coefficients must be finite";
  return {};
}

std::optional<Vec2> Camera::project(const Vec3& p) const {
  if (!(p.z() > 0.0)) return std::nullopt;
  const Vec2 d = distortion.apply(Vec2(p.x() / p.z(), p.y() / p.z()));
  return Vec2(fx * d.x() + cx, fy * d.y() + cy);
}

std::optional<Vec3> Camera::unproject(const Vec2& pixel) const {
  const auto u = distortion.invert(Vec2((pixel.x() - cx) / fx, (pixel.y() - cy) / fy));
  if (!u) return std::nullopt;
  return Vec3(u->x(), u->y(), 1.0).normalized();
}

std::optional<Ray> Camera::pixel_ray(const Vec2& pixel) const {
  const auto dir = unproject(pixel);
  if (!dir) return std::nullopt;
  return Ray{Vec3::Zero(), *dir};
}

}  // namespace hmd::optics
