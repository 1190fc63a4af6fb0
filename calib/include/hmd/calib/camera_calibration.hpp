// Step 1 of the headset calibration (paper §4.1, after Bouguet/Zhang): the eye camera's intrinsics and
// Brown–Conrady distortion from views of a flat target. OpenCV finds the features; Zhang's closed form
// starts the solve; Ceres refines every parameter and view pose by least squares on reprojection
// errors (px), and its covariance gives the parameters' standard deviations.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "hmd/optics/camera.hpp"
#include "hmd/sim/target_capture.hpp"

namespace hmd::calib {

using optics::Vec2;
using Mat9 = Eigen::Matrix<double, 9, 9>;

/// The target's features in an 8-bit grey image, in PlanarTarget::features() order (sub-pixel, px);
/// empty when the whole pattern is not found.
std::optional<std::vector<Vec2>> detect_target(const cv::Mat& grey, const sim::PlanarTarget& target);

struct CameraCalibrationOptions {
  bool tangential = true;  ///< estimate p1, p2 (else fixed at 0)
  bool k3 = true;          ///< estimate k3 (else fixed at 0)
  int max_iterations = 200;
  std::string validate() const;
};

/// The intrinsic parameters in the solver's order: fx, fy, cx, cy (px), k1, k2, k3, p1, p2.
inline constexpr std::array<const char*, 9> kIntrinsicNames = {"fx", "fy", "cx", "cy", "k1",
                                                               "k2", "k3", "p1", "p2"};

struct CameraCalibration {
  optics::Camera camera;
  std::array<double, 9> stddev{};  ///< 1σ of each intrinsic (kIntrinsicNames order); 0 when fixed
  Eigen::Matrix<double, 9, 9> covariance = Eigen::Matrix<double, 9, 9>::Zero();
  std::vector<optics::Pose> camera_from_target;  ///< each view's target pose
  std::vector<double> view_rms_px;               ///< each view's RMS reprojection error
  double rms_px = 0.0;                           ///< over every feature of every view
  double initial_fx = 0.0, initial_fy = 0.0;     ///< the closed form's focal lengths, px
  int iterations = 0;
  double seconds = 0.0;
};

/// Calibrates from the features of three or more views (each in PlanarTarget::features() order) on a
/// `width` × `height` sensor. Throws InputError when the views cannot determine the camera (too few,
/// all parallel to the image plane, or a solve that does not converge).
CameraCalibration calibrate_camera(const std::vector<std::vector<Vec2>>& views,
                                   const sim::PlanarTarget& target, int width, int height,
                                   const CameraCalibrationOptions& options = {});

/// A target's pose seen by a calibrated camera (PnP): OpenCV's planar solution, refined by Ceres over
/// every frame's features (all frames of one static view), with its covariance.
struct TargetPose {
  optics::Pose camera_from_target;
  /// Of (angle-axis rad, translation mm) of camera_from_target, scaled by the residual variance.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double rms_px = 0.0;
  int features = 0;
};
/// `intrinsics_covariance` (kIntrinsicNames order, from calibrate_camera) adds the intrinsics' error:
/// the pose's change with them, −(JₚᵀJₚ)⁻¹JₚᵀJₖ, carries it to first order.
TargetPose estimate_target_pose(const optics::Camera& camera, const std::vector<std::vector<Vec2>>& frames,
                                const sim::PlanarTarget& target,
                                const Mat9& intrinsics_covariance = Mat9::Zero());

/// The features a detector would find for a camera and pose: corner images, or the centroids of the
/// dots' images (not the images of their centres: perspective and distortion shift them). For
/// residuals, overlays and noise-free tests. Circle-grid solves take that shift out of the observations.
std::vector<Vec2> reproject(const optics::Camera& camera, const optics::Pose& camera_from_target,
                            const sim::PlanarTarget& target);

}  // namespace hmd::calib
