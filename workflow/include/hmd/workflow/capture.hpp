// The calibration capture sets rendered from a headset scene (the truth), one function a step
// (docs/calibration.md): the sim's capture writers with their summaries, and every set at once in
// calibrate_all's layout.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hmd/sim/point_cloud.hpp"
#include "hmd/sim/target_capture.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

/// What every capture starts from: the headset scene with its overrides, and where the set goes.
struct CaptureScene {
  std::string headset;
  std::vector<std::string> overrides;
  std::string output;  ///< the set's directory (a file for the lens scan)
  std::uint64_t seed = 1;
};

/// Step 1: `views` poses of `target` in front of the eye camera.
StepReport capture_camera_step(const CaptureScene& scene, const sim::PlanarTarget& target, int views, bool quiet);
/// Step 2: the target on the display ("camera-pose") or on the hot mirror ("mirror"); a target of
/// pitch 0 is fitted to the view.
StepReport capture_placed_step(const CaptureScene& scene, const sim::PlanarTarget& target, const std::string& step,
                               int frames);
/// Step 3: a point cloud of both lens surfaces (PLY or XYZ by the output's extension).
StepReport capture_lens_scan_step(const CaptureScene& scene, const sim::LensScanOptions& options);
/// Step 4: the ring pattern through the lens at `wavelength_nm`, at each pattern distance (mm).
StepReport capture_ior_step(const CaptureScene& scene, double wavelength_nm, const std::vector<double>& distances_mm,
                            double camera_distance_mm);
/// Step 5: the lens holder's reflective ring lit by the ring lights only (progress on stderr unless `quiet`).
StepReport capture_lens_holder_step(const CaptureScene& scene, int frames, int spp, bool quiet);

struct CaptureAllOptions {
  CaptureScene scene;  ///< output: the directory to fill
  double visible_nm = 560.0;  ///< the second IOR wavelength (the first is the scene's)
  bool quiet = false;         ///< no progress on stderr (core::Progress: the sets done, rate, ETA)
};
/// Every set of steps 1–6 in calibrate_all's layout; each set's summary to `log` as it is written,
/// after a "== stage" line. The report's document lists every set's summary document.
StepReport capture_all(const CaptureAllOptions& options, const Log& log);

}  // namespace hmd::workflow
