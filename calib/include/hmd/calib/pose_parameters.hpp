// A rigid pose as six parameters (rotation vector rad, translation mm): the form the Ceres residuals
// and the pose covariances use. Shared by the camera calibration and the headset-pose steps.
#pragma once

#include <Eigen/Geometry>

#include "hmd/optics/frames.hpp"

namespace hmd::calib {

using PoseParameters = Eigen::Matrix<double, 6, 1>;

inline optics::Pose pose_from_parameters(const PoseParameters& q) {
  optics::Pose pose = optics::Pose::Identity();
  const optics::Vec3 w = q.head<3>();
  if (w.norm() > 0) pose.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  pose.translation() = q.tail<3>();
  return pose;
}

inline PoseParameters parameters_of(const optics::Pose& pose) {
  const Eigen::AngleAxisd aa(pose.linear());
  PoseParameters q;
  q << aa.angle() * aa.axis(), pose.translation();
  return q;
}

}  // namespace hmd::calib
