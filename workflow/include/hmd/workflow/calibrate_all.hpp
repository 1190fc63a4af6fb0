// Every calibration step over one directory of capture sets, in order (docs/calibration.md, "All
// steps"): each step's file beside the calibrated headset, and the report of them all.
#pragma once

#include <string>
#include <vector>

#include "hmd/calib/glint_lut.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

struct CalibrateAllOptions {
  std::string captures;  ///< capture_all's layout (camera/ first; the other sets where present)
  std::string nominal;   ///< the headset's nominal (CAD) scene, which the results update
  std::string output;    ///< the calibrated headset file; the steps' files go beside it
  int glint_render_spp = calib::GlintLutOptions{}.render_spp;  ///< of the glint LUT's renders
  bool quiet = false;  ///< no progress on stderr (core::Progress: the steps done, rate, ETA)
  /// A headset scene to score the lens profile's surfaces against in its report (the pipeline's
  /// built headset); no step reads it. Empty for a real headset.
  std::string truth;
};

/// The steps' files that were written (empty: that step's set was absent).
struct CalibrationFiles {
  std::string camera, camera_pose, mirror, lens_profile, lens_holder, eye;
  std::vector<std::string> ior;
};

struct CalibrationReport {
  CalibrationFiles files;
  std::string report_file;  ///< report.json beside the output
  nlohmann::json document;  ///< its content: every step's document (values, residuals, 1σ, truth errors)
};

/// Runs the steps whose sets are present; a "== stage" line and each step's summary go to `log` as
/// they happen. Throws InputError when a set lacks what it builds on (the IOR sets need the lens
/// scan; the lens holder needs camera-pose and mirror).
CalibrationReport calibrate_all(const CalibrateAllOptions& options, const Log& log);

}  // namespace hmd::workflow
