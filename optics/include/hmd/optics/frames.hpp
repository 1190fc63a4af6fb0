// Rays and named rigid frames. Lengths in mm, angles in radians.
// Name every transform after the frames it maps: `world_from_surface * p_in_surface = p_in_world`.
#pragma once

#include <Eigen/Geometry>

namespace hmd::optics {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
/// A rigid transform `a_from_b` (rotation + translation, mm).
using Pose = Eigen::Isometry3d;

/// A ray: origin (mm) and unit direction, in whichever frame its name says.
struct Ray {
  Vec3 origin = Vec3::Zero();
  Vec3 direction = Vec3::UnitZ();

  Vec3 at(double t) const { return origin + t * direction; }
};

/// Maps a ray into another frame: `a_from_b * ray_in_b`.
inline Ray transform(const Pose& a_from_b, const Ray& ray_in_b) {
  return {a_from_b * ray_in_b.origin, a_from_b.linear() * ray_in_b.direction};
}

/// A pose from a translation (mm) and intrinsic Z-Y-X Euler angles (radians): yaw about y, pitch
/// about x, roll about z, applied as R = Ry(yaw) * Rx(pitch) * Rz(roll).
Pose pose_from_yaw_pitch_roll(const Vec3& translation_mm, double yaw, double pitch, double roll);

/// Two unit vectors completing `axis` (unit) to a right-handed orthonormal basis.
void orthonormal_basis(const Vec3& axis, Vec3& u, Vec3& v);

}  // namespace hmd::optics
