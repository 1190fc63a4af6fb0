// Step 5, the lens's pose as set in its holder, from the reflective ring seen in the hot mirror
// (docs/calibration.md, "Lens holder"), and its result file hmdsim.lens-holder/1 (writer and reader).
#pragma once

#include <string>
#include <vector>

#include "hmd/calib/lens_holder.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

struct LensHolderStepOptions {
  std::string capture;                 ///< a lens-holder capture set
  std::string nominal;                 ///< the headset design (ring radii, face depth, nominal lens) …
  std::vector<std::string> overrides;  ///< … with these overrides
  std::string camera, camera_pose, mirror;  ///< the files of steps 1 and 2
  std::string output;                  ///< the document's file (empty: none)
  std::string overlay;                 ///< a directory for the first frame with the fitted ring
};

struct LensHolderReport : StepReport {
  calib::LensHolderFit fit;
};
LensHolderReport calibrate_lens_holder_step(const LensHolderStepOptions& options);

/// The lens's pose in the HMD frame (hmd_from_lens) of a lens-holder file. InputError naming file and field.
optics::Pose read_lens_holder_pose(const std::string& path);

}  // namespace hmd::workflow
