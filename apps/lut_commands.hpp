// `hmdsim lut build | query | inspect`: the pupil-to-screen lookup tables (docs/lut-format.md).
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "hmd/calib/gaze_eval.hpp"
#include "hmd/calib/gaze_lut_build.hpp"

namespace hmd::app {

void add_lut_commands(CLI::App& app);

/// `hmdsim lut build`.
struct LutBuildFlags {
  std::string headset, output, eye, csv;
  std::vector<std::string> overrides;
  calib::LutBuildOptions options;
  bool json = false;
};
void run_lut_build(const LutBuildFlags& f);

/// `hmdsim lut inspect`.
struct LutInspectFlags {
  std::string lut, output, headset;
  std::vector<std::string> overrides;
  calib::LutBuildOptions options;
  int check = 0;
  bool json = false;
};
void run_lut_inspect(const LutInspectFlags& f);

/// `hmdsim eval gaze`: the frames rendered from `headset`, the table built from `lut_headset`
/// (default: `headset`), and optionally a baseline table on the same frames.
struct GazeFlags {
  std::string headset, lut, lut_headset, baseline_lut, baseline_headset, output;
  std::vector<std::string> overrides;
  calib::GazeEvalOptions options;
  bool json = false, quiet = false;
};
void run_eval_gaze(const GazeFlags& f);

}  // namespace hmd::app
