// Step 2, the camera's and the hot mirror's poses in the HMD frame (docs/calibration.md, "Camera
// pose" and "Mirror"), and their result files hmdsim.camera-pose/1 and hmdsim.mirror-pose/1: the
// writers (the steps' documents) and the readers.
#pragma once

#include <string>
#include <utility>

#include <Eigen/Core>

#include "hmd/calib/headset_pose.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

struct PoseStepOptions {
  std::string capture;      ///< the step's capture set (camera-pose or mirror)
  std::string camera;       ///< a camera-calibration file (step 1)
  std::string camera_pose;  ///< a camera-pose file (the mirror step only)
  std::string output;       ///< the document's file (empty: none)
  std::string overlay;      ///< a directory for the first frame's found-versus-fitted image
};

struct CameraPoseReport : StepReport {
  calib::CameraPose pose;
};
/// The camera from the target on the display. Throws InputError when no frame shows the target.
CameraPoseReport calibrate_camera_pose_step(const PoseStepOptions& options);

struct MirrorPoseReport : StepReport {
  calib::MirrorPose mirror;
};
/// The mirror from the target seen in it, through the camera placed by step 2.
MirrorPoseReport calibrate_mirror_step(const PoseStepOptions& options);

/// hmd_from_camera and its 6×6 covariance (angle-axis rad, translation mm, of camera_from_hmd's
/// parameters) from a camera-pose file. InputError naming file and field.
std::pair<optics::Pose, Eigen::Matrix<double, 6, 6>> read_camera_pose(const std::string& path);

/// hmd_from_mirror of a mirror-pose file. InputError naming file and field.
optics::Pose read_mirror_pose(const std::string& path);

/// The pose at `pointer` (sim::pose_json's form) of a step's result file, which must be of `format`
/// ("hmdsim.mirror-pose/1", …). InputError naming file and field.
optics::Pose read_step_pose(const std::string& path, const std::string& format, const std::string& pointer);

}  // namespace hmd::workflow
