// The lookup-table jobs (docs/lut-format.md, docs/calibration.md "Eye position"): build a gaze
// LUT, build a glint LUT, draw and check a gaze LUT, and evaluate gaze through a LUT on frames
// rendered from a headset (docs/pipeline.md, "eval gaze").
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hmd/calib/glint_lut.hpp"
#include "hmd/calib/gaze_eval.hpp"
#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

struct LutBuildJob {
  std::string headset;                 ///< the scene (or calibrated headset) to trace …
  std::vector<std::string> overrides;  ///< … with these overrides
  std::string eye;                     ///< "left", "right" or empty: the side the headset must model
  std::string output;                  ///< the LUT file
  std::string csv;                     ///< its samples as CSV too (empty: none)
  calib::LutBuildOptions options;
};
StepReport build_gaze_lut_job(const LutBuildJob& job);

struct GlintLutJob {
  std::string headset;
  std::vector<std::string> overrides;
  std::string output;
  calib::GlintLutOptions options;
  int check = 0;  ///< held-out eye positions to locate (0: none)
  bool quiet = false;
};
StepReport build_glint_lut_job(const GlintLutJob& job);

struct LutInspectJob {
  std::string lut, output;  ///< the table; its picture (PNG)
  std::string headset;      ///< the scene it was built from (needed by `check`) …
  std::vector<std::string> overrides;
  calib::LutBuildOptions options;
  int check = 0;  ///< held-out rotations traced against the table (0: none)
};
StepReport inspect_gaze_lut_job(const LutInspectJob& job);

/// The frames rendered from `headset`, the table built from `lut_headset` (default: `headset`),
/// and optionally a baseline table on the same frames.
struct GazeEvalJob {
  std::string headset, lut, lut_headset, baseline_lut, baseline_headset;
  std::vector<std::string> overrides;
  std::string output;  ///< a directory for gaze_eval.json and gaze_error.png (empty: none)
  calib::GazeEvalOptions options;
  /// The frames' user drawn from the population (sim::draw_user) for this seed; none: the
  /// headset's own eye. The table and the model keep the headset's (or lut_headset's) eye.
  std::optional<std::uint64_t> draw_user;
  /// Also the model-based gaze (docs/gaze.md) on the same frames, through the optics of the
  /// table's headset (`lut_headset`, else `headset`).
  bool model_gaze = false;
  calib::ModelGazeOptions model;
  bool quiet = false;
};
struct GazeEvalReport : StepReport {
  std::vector<calib::GazeEvaluation> evaluations;  ///< the table's, the baseline's, the model-based gaze's
};
GazeEvalReport evaluate_gaze_job(const GazeEvalJob& job);

}  // namespace hmd::workflow
