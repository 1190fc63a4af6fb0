// `hmdsim capture STEP` (render a calibration capture set from a headset scene) and
// `hmdsim calibrate STEP` (recover the headset's parameters from captures; docs/calibration.md).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "hmd/calib/eye_position.hpp"

namespace hmd::app {

void add_calibrate_commands(CLI::App& app);

/// `hmdsim capture all`: every capture set of the headset (the truth) into `output`.
struct AllCaptureFlags {
  std::string headset, output;
  std::vector<std::string> overrides;
  std::uint64_t seed = 1;
  double visible_nm = 560.0;
};
void run_capture_all(const AllCaptureFlags& f);

/// `hmdsim calibrate all`: every step on the capture sets, the calibrated headset at `output`.
struct AllFlags {
  std::string captures, nominal, output;
  int glint_render_spp = calib::GlintLutOptions{}.render_spp;
};
void run_calibrate_all(const AllFlags& f);

}  // namespace hmd::app
