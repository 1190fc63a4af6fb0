#include "hmd/optics/frames.hpp"

#include <cmath>

namespace hmd::optics {

Pose pose_from_yaw_pitch_roll(const Vec3& translation_mm, double yaw, double pitch, double roll) {
  Pose pose = Pose::Identity();
  pose.linear() = (Eigen::AngleAxisd(yaw, Vec3::UnitY()) * Eigen::AngleAxisd(pitch, Vec3::UnitX()) *
                   Eigen::AngleAxisd(roll, Vec3::UnitZ()))
                      .toRotationMatrix();
  pose.translation() = translation_mm;
  return pose;
}

void orthonormal_basis(const Vec3& axis, Vec3& u, Vec3& v) {
  // Pick the world axis least aligned with `axis` so the cross product is well conditioned.
  const Vec3 helper = std::abs(axis.x()) < 0.6 ? Vec3::UnitX() : Vec3::UnitY();
  u = axis.cross(helper).normalized();
  v = axis.cross(u);
}

}  // namespace hmd::optics
