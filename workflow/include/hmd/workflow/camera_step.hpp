// Step 1, the eye camera's intrinsics (docs/calibration.md, "Camera"), and its result file
// hmdsim.camera-calibration/1: the writer (calibrate_camera_step's document) and the reader.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hmd/calib/camera_calibration.hpp"
#include "hmd/sim/target_capture.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

struct CameraStepOptions {
  /// One capture set (a directory with capture.json, which gives the target and the truth) or images.
  std::vector<std::string> inputs;
  /// The target in images; must be unset for a capture set.
  std::optional<sim::PlanarTarget> target;
  bool tangential = true, k3 = true;  ///< fit p1, p2 and k3
  std::string output;                 ///< the document's file (empty: none)
  std::string overlay;                ///< a directory for found-versus-fitted images (empty: none)
};

struct CameraStepReport : StepReport {
  calib::CameraCalibration fit;
};

/// Detects the target in every image, fits (calib::calibrate_camera) and writes what is asked.
/// Throws InputError when fewer than 3 images show the whole target, or on bad input.
CameraStepReport calibrate_camera_step(const CameraStepOptions& options);

/// The intrinsics and distortion of a camera-calibration file, and into `covariance`, when given,
/// their 9×9 covariance (fx, fy, cx, cy, k1, k2, k3, p1, p2). InputError naming file and field.
optics::Camera read_camera_calibration(const std::string& path, Eigen::Matrix<double, 9, 9>* covariance = nullptr);

}  // namespace hmd::workflow
