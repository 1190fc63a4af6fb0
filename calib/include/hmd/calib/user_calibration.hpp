// The user calibration (docs/gaze.md, "User calibration"): the user fixates a few targets on the
// display; from each frame's pupil ellipse and glints, and the target, analysis by synthesis through
// the calibrated headset's exact optics fits what differs between people: kappa (the visual axis
// against the optical axis), the anterior cornea's radius (and conic, if asked), the rotation
// centre's distance behind the corneal apex, and where the eye sits in the headset.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "hmd/calib/model_gaze.hpp"
#include "hmd/sim/scene.hpp"
#include "hmd/sim/user_eye.hpp"

namespace hmd::calib {

/// The calibration's display targets (px): where the headset eye's visual axis meets the display
/// when its optical axis is turned over a k × k grid of yaw and pitch within ±`spread_deg`
/// (`count` = k², k = 2…5), or the centre and the four corners (`count` = 5); row by row, top first.
/// Throws ParameterError("targets") for another count, InputError when a target misses the display.
std::vector<optics::Vec2> fixation_targets(const sim::Scene& headset, int count, double spread_deg = 15.0,
                                           double wavelength_nm = 550.0);

struct UserCalibrationOptions {
  ModelGazeOptions model;           ///< the per-frame start and the residuals' σ
  double fixation_sigma_deg = 0.2;  ///< 1σ of where a fixating user's visual axis points
  /// Also the anterior cornea's conic: the glints spread over the cornea see it (1σ about 0.007
  /// against the population's 0.18), and a conic held wrong moves the rest (docs/gaze.md).
  bool fit_conic = true;
  /// The population the fit is pulled towards (1σ; docs/calibration.md, "Users"), around the
  /// headset eye's values: a weak prior that keeps a poorly seen parameter at the typical eye.
  double prior_kappa_horizontal_deg = 1.5, prior_kappa_vertical_deg = 1.0, prior_cornea_radius_mm = 0.25,
         prior_cornea_conic = 0.18, prior_apex_distance_mm = 1.0;
  int min_frames = 4;  ///< fixation frames with a gaze needed
  std::string validate() const;
};

/// A target frame: what the tracker found, and where on the display the user looked (px).
struct Fixation {
  GazeObservation observation;
  optics::Vec2 target_px = optics::Vec2::Zero();
};

struct FixationFit {
  bool used = false;
  std::string why;  ///< when not used
  /// Where the visual axis meets the display: with the headset eye (before) and the user's (after).
  std::optional<optics::Vec2> before_px, after_px;
  double before_deg = 0.0, after_deg = 0.0;  ///< the angle to the target, seen from the eye
  int glints_used = 0;
  double pupil_diameter_mm = 0.0;
  double glint_rms_deg = 0.0, pupil_rms_mm = 0.0;
};

struct UserCalibration {
  sim::UserEye user;
  std::vector<FixationFit> fixations;  ///< one a given frame
  int frames_used = 0;
  double fixation_rms_deg = 0.0;  ///< over the used frames, after
  int iterations = 0;
};

/// Fits the user through `headset` (a calibrated headset; its eye is the start and the prior's
/// centre). Throws InputError when fewer than min_frames frames give a gaze.
UserCalibration calibrate_user(const sim::Scene& headset, const std::vector<Fixation>& fixations,
                               const UserCalibrationOptions& options = {});

}  // namespace hmd::calib
