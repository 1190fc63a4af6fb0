// Step 2 of the headset calibration (paper §4.1): the eye camera's pose in the HMD frame from a pattern
// fixed on the display (the mirror taken out), then the hot mirror's pose from a pattern fixed on its
// coated face. Both patterns' placements are known from the CAD model; the camera's intrinsics come
// from step 1. Uncertainties are propagated to first order from the PnP covariances.
#pragma once

#include <Eigen/Core>

#include "hmd/calib/camera_calibration.hpp"

namespace hmd::calib {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using optics::Vec3;

struct CameraPose {
  optics::Pose hmd_from_camera;
  /// Of δ = (rotation rad, translation mm) in hmd_from_camera · exp(δ): a perturbation in the camera frame.
  Mat6 covariance = Mat6::Zero();
  Vec3 position_sd_mm = Vec3::Zero();   ///< 1σ of the camera centre in the HMD frame
  Vec3 rotation_sd_deg = Vec3::Zero();  ///< 1σ of the rotation about the camera's x, y, z
  TargetPose fit;
};

/// The camera pose from its view(s) of the display pattern at hmd_from_target.
CameraPose camera_pose_from_display(const optics::Camera& camera,
                                    const std::vector<std::vector<Vec2>>& frames,
                                    const sim::PlanarTarget& target, const optics::Pose& hmd_from_target,
                                    const Mat9& intrinsics_covariance = Mat9::Zero());

struct MirrorPose {
  optics::Pose hmd_from_mirror;
  double tilt_deg = 0.0;  ///< the normal turned about +y from +z towards +x (the scene's tilt_deg)
  double roll_deg = 0.0;  ///< the normal's turn out of the x–z plane, asin(n_y) (0 in the CAD model)
  Vec3 center_sd_mm = Vec3::Zero();
  double tilt_sd_deg = 0.0, roll_sd_deg = 0.0;  ///< with the camera pose's uncertainty included
  TargetPose fit;
};

/// The mirror pose from the calibrated camera's view(s) of the pattern at mirror_from_target. The
/// camera pose's and this view's errors are added as if independent; the intrinsics' error, shared by
/// both, is counted in each (an approximation: parts of it cancel between the two poses).
MirrorPose mirror_pose_from_target(const optics::Camera& camera, const optics::Pose& hmd_from_camera,
                                   const Mat6& camera_covariance,
                                   const std::vector<std::vector<Vec2>>& frames,
                                   const sim::PlanarTarget& target, const optics::Pose& mirror_from_target,
                                   const Mat9& intrinsics_covariance = Mat9::Zero());

}  // namespace hmd::calib
