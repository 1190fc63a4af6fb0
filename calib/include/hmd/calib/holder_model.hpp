// The lens-holder step's forward model, templated for Ceres' automatic derivatives: an edge point's
// viewing ray reflected by the hot mirror meets the ring plane of a candidate lens placement, and the
// ring circle's point at that angle is projected back into the camera through the mirror. Internal to
// calib (the tests check its derivatives).
#pragma once

#include <array>
#include <cmath>
#include <optional>

#include "hmd/calib/camera_model.hpp"
#include "hmd/calib/lens_holder.hpp"
#include "hmd/optics/interaction.hpp"
#include "hmd/calib/pose_parameters.hpp"

namespace hmd::calib {

/// The lens axis (lens +z, HMD frame) for yaw and pitch (rad), as the scene defines them.
template <typename T>
void lens_axis(const T& yaw, const T& pitch, T* a) {
  using std::cos;
  using std::sin;
  a[0] = -sin(yaw) * cos(pitch);
  a[1] = -sin(pitch);
  a[2] = -cos(yaw) * cos(pitch);
}

/// An edge point's viewing ray after the mirror (HMD frame): it leaves the mirror at `origin`.
struct MirroredRay {
  Vec3 origin, direction;
};

inline std::optional<MirroredRay> mirrored_ray(const HolderView& view, const Vec2& pixel) {
  const std::optional<Vec3> d_cam = view.camera.unproject(pixel);
  if (!d_cam) return std::nullopt;
  const Vec3 o = view.hmd_from_camera.translation(), d = view.hmd_from_camera.linear() * *d_cam;
  const Vec3 m = view.hmd_from_mirror.translation(), n = view.hmd_from_mirror.linear().col(2);
  const double t = (m - o).dot(n) / d.dot(n);
  if (!(t > 0.0)) return std::nullopt;
  return MirroredRay{o + t * d, optics::reflect(d, n)};
}

/// The view's fixed parts as the templated model takes them.
struct ViewConstants {
  std::array<double, 9> intrinsics;
  std::array<double, 6> camera_from_hmd;
  Vec3 mirror_point, mirror_normal;
  explicit ViewConstants(const HolderView& v)
      : intrinsics(intrinsics_array(v.camera)),
        mirror_point(v.hmd_from_mirror.translation()),
        mirror_normal(v.hmd_from_mirror.linear().col(2)) {
    const PoseParameters q = parameters_of(v.hmd_from_camera.inverse());
    std::copy(q.data(), q.data() + 6, camera_from_hmd.begin());
  }
};

/// The pixel of a point (HMD frame) seen in the mirror: the camera's image of its mirror image.
template <typename T>
bool project_mirrored(const ViewConstants& k, const T* p, T* pixel) {
  T along = T(0);
  for (int i = 0; i < 3; ++i) along += (p[i] - T(k.mirror_point[i])) * T(k.mirror_normal[i]);
  T image[3];
  for (int i = 0; i < 3; ++i) image[i] = p[i] - T(2) * along * T(k.mirror_normal[i]);
  T intrinsics[9], pose[6];
  for (int i = 0; i < 9; ++i) intrinsics[i] = T(k.intrinsics[i]);
  for (int i = 0; i < 6; ++i) pose[i] = T(k.camera_from_hmd[i]);
  return project_target_point(intrinsics, pose, image, pixel);
}

/// The synthesised edge for a measured point: where its ray meets the ring plane gives the angle about
/// the ring's centre; the circle's point at that angle is projected back through the mirror.
template <typename T>
bool synthesise(const ViewConstants& k, const MirroredRay& ray, double radius, double face_z, const T* vertex,
                const T* angles, T* pixel, T* hit_radius = nullptr) {
  T a[3], c[3];
  lens_axis(angles[0], angles[1], a);
  for (int i = 0; i < 3; ++i) c[i] = vertex[i] + T(face_z) * a[i];
  T denom = T(0), num = T(0);
  for (int i = 0; i < 3; ++i) {
    denom += T(ray.direction[i]) * a[i];
    num += (c[i] - T(ray.origin[i])) * a[i];
  }
  using std::abs;
  using std::sqrt;
  if (!(abs(denom) > T(1e-9))) return false;
  const T s = num / denom;
  T v[3];
  for (int i = 0; i < 3; ++i) v[i] = T(ray.origin[i]) + s * T(ray.direction[i]) - c[i];
  const T len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (!(len > T(1e-9))) return false;
  if (hit_radius) *hit_radius = len;
  T p[3];
  for (int i = 0; i < 3; ++i) p[i] = c[i] + T(radius) * v[i] / len;
  return project_mirrored(k, p, pixel);
}

/// Ceres residual: the measured edge point's distance from its synthesised edge along the measured
/// gradient, px.
struct RingEdgeResidual {
  const ViewConstants* view;
  MirroredRay ray;
  Vec2 pixel, normal;
  double radius, face_z;
  template <typename T>
  bool operator()(const T* vertex, const T* angles, T* residual) const {
    T synth[2];
    if (!synthesise(*view, ray, radius, face_z, vertex, angles, synth)) return false;
    residual[0] = (synth[0] - T(pixel.x())) * T(normal.x()) + (synth[1] - T(pixel.y())) * T(normal.y());
    return true;
  }
};

}  // namespace hmd::calib
