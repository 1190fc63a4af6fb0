// Step 4, the lens's refractive index at one wavelength from the ring pattern seen through it
// (docs/calibration.md, "Lens IOR"), and its result file hmdsim.lens-ior/1 (writer and reader).
#pragma once

#include <string>
#include <utility>

#include "hmd/calib/lens_ior.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

struct LensIorStepOptions {
  std::string capture;  ///< an ior capture set
  std::string camera;   ///< a camera-calibration file (step 1)
  std::string lens;     ///< the lens's system file (step 3, or the design)
  std::string output;   ///< the document's file (empty: none)
  std::string overlay;  ///< a directory for measured-versus-synthesised ring images (empty: none)
  calib::IorFitOptions fit;
};

struct LensIorReport : StepReport {
  calib::IorFit fit;
};
LensIorReport calibrate_lens_ior_step(const LensIorStepOptions& options);

/// (wavelength nm, IOR) of a lens-ior file. InputError naming file and field.
std::pair<double, double> read_lens_ior(const std::string& path);

}  // namespace hmd::workflow
