// Step 6's registration loop (paper §4.2): the user looks at a marker on the display; the marker
// moves by α·D·(c_g − c_p), c_g the glint ring's centre and c_p the pupil centre in the eye-camera
// image (D maps image px to display px), until the glints ring the pupil: the eye then looks along
// the camera's (mirrored) axis, the "characteristic" gaze.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hmd/calib/glint_features.hpp"

namespace hmd::calib {

/// D of the marker step: display px per image px of the pupil centre, at the straight-ahead gaze of
/// the model's eye (central differences of trace_gaze_sample over ±0.5° of yaw and pitch).
Eigen::Matrix2d display_from_image_step(const sim::Scene& model, const LutBuildOptions& options = {});

struct RegistrationOptions {
  double alpha = 0.8;          ///< of the step α·D·(c_g − c_p)
  double tolerance_px = 0.25;  ///< converged when |c_g − c_p| is below this
  int max_iterations = 20;
  std::string validate() const;
};

struct RegistrationStep {
  Vec2 marker_px = Vec2::Zero();
  std::optional<GlintFeatures> features;  ///< empty when the frame gave no glint ring or pupil
};

struct Registration {
  std::vector<RegistrationStep> steps;  ///< the last is the registered frame when converged
  bool converged = false;
};

/// Runs the loop from `start_px`. `look(marker_px, step)` shows the marker, lets the eye settle and
/// returns the frame's features (a real headset grabs a camera frame; the simulator renders one).
/// Stops when a frame has no features (the last step says so).
Registration register_eye(const std::function<std::optional<GlintFeatures>(const Vec2&, int)>& look,
                          const Eigen::Matrix2d& display_from_image, const Vec2& start_px,
                          const RegistrationOptions& options = {});

}  // namespace hmd::calib
