// The calibrated headset file from the steps' result files (docs/calibration.md, "The calibrated
// headset"): each given file's values replace the nominal ones.
#pragma once

#include <string>
#include <vector>

#include "hmd/sim/calibrated_scene.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

struct HeadsetStepOptions {
  std::string nominal;  ///< the headset's nominal (CAD) scene
  std::string output;   ///< the calibrated headset file
  /// The steps' files (empty: that step's values stay nominal). A lens holder's pose replaces the
  /// lens profile's (the lens as the user set it).
  std::string camera, camera_pose, mirror, lens_profile, lens_holder, eye;
  std::string user;  ///< the user calibration's file (calibrate gaze -o)
  std::vector<std::string> ior;  ///< one or two lens-ior files (two wavelengths)
};

struct HeadsetReport : StepReport {
  sim::HeadsetCalibration calibration;
};
/// Reads the steps' files and writes the calibrated headset (sim::write_calibrated_scene).
HeadsetReport calibrate_headset_step(const HeadsetStepOptions& options);

}  // namespace hmd::workflow
