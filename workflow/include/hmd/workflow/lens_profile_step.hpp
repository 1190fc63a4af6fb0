// Step 3, the lens's surfaces and pose from a scanned point cloud (docs/calibration.md, "Lens
// profile"), and its report file hmdsim.lens-profile/1 (writer and reader of the lens's pose).
#pragma once

#include <string>
#include <vector>

#include "hmd/calib/lens_profile.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

struct LensProfileStepOptions {
  std::string cloud;                   ///< the scan: PLY or XYZ, HMD frame, mm
  std::string output;                  ///< the fitted lens as a system file (hmdsim.system/1; empty: none)
  std::string report;                  ///< the report file (needs `output`, which it names; empty: none)
  std::string truth;                   ///< a headset scene with the true lens (empty: none) …
  std::vector<std::string> overrides;  ///< … and its overrides
  calib::LensProfileOptions fit;
};

struct LensProfileReport : StepReport {
  calib::LensProfileFit fit;
};
/// Fits the profile and writes what is asked; the document is the report's.
LensProfileReport calibrate_lens_profile_step(const LensProfileStepOptions& options);

/// The fitted lens of a lens-profile report: its pose in the HMD frame and its system file (the
/// report's `system_file`, relative to the report's directory). InputError naming file and field.
struct ProfiledLens {
  optics::Pose hmd_from_lens;
  std::string system_file;
};
ProfiledLens read_lens_profile_report(const std::string& path);

}  // namespace hmd::workflow
