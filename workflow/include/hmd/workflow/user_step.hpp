// The user calibration (docs/gaze.md, "User calibration"): the capture of a user fixating targets
// on the display, and the fit of the user's eye through a calibrated headset, written as the user
// file hmdsim.user/1 (sim/user_eye.hpp) that `calibrate headset --user`, `gaze --user` and
// `eval gaze --user` take.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/calib/user_calibration.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

struct GazeCaptureOptions {
  std::string headset;                 ///< the simulated user: this headset scene …
  std::vector<std::string> overrides;  ///< … with these overrides (the truth: the user's eye)
  std::string output;                  ///< the capture set's directory
  std::optional<std::uint64_t> draw_user;  ///< the user drawn from the population for this seed (sim::draw_user)
  int targets = 9;                     ///< calib::fixation_targets: 5 or k² (4 … 25)
  double spread_deg = 15.0;            ///< the targets' gaze range, ± degrees of yaw and pitch
  int spp = 4;
  std::uint64_t seed = 1;
  bool quiet = false;  ///< no progress line
};
/// Renders the user fixating each target (calib::render_looking_at) and writes the gaze set with
/// the truth (the user's eye, each frame's rotation and pupil).
StepReport capture_gaze_step(const GazeCaptureOptions& options);

struct GazeCalibrationOptions {
  std::string capture;                 ///< a gaze capture set
  std::string headset;                 ///< the calibrated headset the frames were taken with …
  std::vector<std::string> overrides;  ///< … with these overrides
  std::string output;                  ///< the user file (empty: none)
  std::string method = "hybrid";       ///< the pupil tracker (as `hmdsim gaze` runs it)
  calib::UserCalibrationOptions fit;
};
struct GazeCalibrationReport : StepReport {
  calib::UserCalibration calibration;
};
/// Tracks every frame, fits the user, writes the user file: the user's values with 1σ, each
/// fixation's fit, and the error against the truth when the set has one.
GazeCalibrationReport calibrate_gaze_step(const GazeCalibrationOptions& options);

}  // namespace hmd::workflow
