// The pinhole + Brown–Conrady projection as a template over the scalar type, for Ceres' automatic
// derivatives. The same model as optics::Camera::project (tests hold them equal).
#pragma once

#include <array>

#include <ceres/rotation.h>

#include "hmd/optics/camera.hpp"

namespace hmd::calib {

/// A camera's 9 intrinsics in the solvers' order: fx, fy, cx, cy (px), k1, k2, k3, p1, p2.
inline std::array<double, 9> intrinsics_array(const optics::Camera& c) {
  const optics::Distortion& d = c.distortion;
  return {c.fx, c.fy, c.cx, c.cy, d.k1, d.k2, d.k3, d.p1, d.p2};
}

/// The 9 intrinsics (intrinsics_array's order) and a pose (angle-axis, translation mm, camera from
/// target) project a target point (mm) to a pixel; false when the point is not in front of the camera.
/// The point may be of the scalar type or plain doubles.
template <typename T, typename P>
bool project_target_point(const T* intrinsics, const T* pose, const P* point, T* pixel) {
  const T p_in_target[3] = {T(point[0]), T(point[1]), T(point[2])};
  T p[3];
  ceres::AngleAxisRotatePoint(pose, p_in_target, p);
  p[0] += pose[3];
  p[1] += pose[4];
  p[2] += pose[5];
  if (!(p[2] > T(0))) return false;
  const T x = p[0] / p[2], y = p[1] / p[2];
  const T r2 = x * x + y * y;
  const T& k1 = intrinsics[4];
  const T& k2 = intrinsics[5];
  const T& k3 = intrinsics[6];
  const T& p1 = intrinsics[7];
  const T& p2 = intrinsics[8];
  const T radial = T(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
  const T xd = x * radial + T(2) * p1 * x * y + p2 * (r2 + T(2) * x * x);
  const T yd = y * radial + p1 * (r2 + T(2) * y * y) + T(2) * p2 * x * y;
  pixel[0] = intrinsics[0] * xd + intrinsics[2];
  pixel[1] = intrinsics[1] * yd + intrinsics[3];
  return true;
}

/// Ceres residual: a detected feature minus its projection, px.
struct ReprojectionResidual {
  double point[3];
  double observed[2];
  template <typename T>
  bool operator()(const T* intrinsics, const T* pose, T* residual) const {
    T pixel[2];
    if (!project_target_point(intrinsics, pose, point, pixel)) return false;
    residual[0] = pixel[0] - T(observed[0]);
    residual[1] = pixel[1] - T(observed[1]);
    return true;
  }
};

}  // namespace hmd::calib
