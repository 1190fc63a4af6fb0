// Step 6, the eye's position: the registration capture (the user looks at a marker the loop moves
// until the glint ring's centre meets the pupil's) and the fit against the glint LUT
// (docs/calibration.md, "Eye position"), and its result file hmdsim.eye-position/1 (writer, reader).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hmd/calib/eye_registration.hpp"
#include "hmd/calib/glint_features.hpp"
#include "hmd/calib/glint_lut.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

struct EyeCaptureOptions {
  std::string headset;                 ///< the simulated user: this headset scene …
  std::vector<std::string> overrides;  ///< … with these overrides (the truth)
  std::string model;                   ///< what the loop's controller knows (empty: the headset file as it is)
  std::string output;                  ///< the capture set's directory
  calib::RegistrationOptions registration;
  int spp = 4;
  std::uint64_t seed = 1;
  bool quiet = false;  ///< no progress line
};
struct EyeCaptureReport : StepReport {
  bool converged = false;
  int steps = 0;
};
/// Runs the registration loop, rendering each step, and writes the eye set (also when the loop
/// does not converge, for inspection: then require_converged throws).
EyeCaptureReport capture_eye_step(const EyeCaptureOptions& options);
/// Throws InputError unless the registration converged.
void require_converged(const EyeCaptureReport& report);

struct EyeStepOptions {
  std::string capture;    ///< an eye capture set
  std::string headset;    ///< the calibrated optics (steps 1–5) the glint LUT was built for
  std::string glint_lut;  ///< that LUT's file
  std::string output;     ///< the document's file (empty: none)
  std::string overlay;    ///< a directory for the registered frame with the glint ring (empty: none)
  double max_miss_px = 1.0;  ///< the registered frame's glint-ring-to-pupil distance may be at most this
};
struct EyeStepReport : StepReport {
  calib::EyeLocation location;
};
EyeStepReport calibrate_eye_step(const EyeStepOptions& options);

/// The eye's rotation centre (HMD frame, mm) of an eye-position file. InputError naming file and field.
optics::Vec3 read_eye_position(const std::string& path);

}  // namespace hmd::workflow
