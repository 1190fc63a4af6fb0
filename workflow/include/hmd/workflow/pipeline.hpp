// The main job (docs/pipeline.md): for each eye, a built headset drawn from the nominal design and
// the tolerances (the truth), its sample renders, capture all, calibrate all from the captures and
// the nominal design alone, the calibrated and nominal gaze LUTs, eval gaze on the built headset's
// frames; then report.html, true_vs_recovered.csv and pipeline.json.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hmd/calib/gaze_eval.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

struct PipelineOptions {
  std::vector<std::string> headsets;  ///< the nominal scene of each eye, one or two, of different sides
  std::string output;                 ///< new, or an earlier pipeline's output (which is replaced)
  std::string tolerances;             ///< hmdsim.tolerances/1 (empty: the documented defaults)
  std::uint64_t seed = 1;             ///< of the deviations, the captures and the renders
  int targets = calib::GazeEvalOptions{}.targets;  ///< display targets of eval gaze
  bool quiet = false;  ///< no progress lines on stderr from the long stages
  /// Continue an interrupted run in `output` from the first stage it did not finish
  /// (output/pipeline-stages.json records the finished ones and the inputs, which must be the same).
  bool resume = false;
};

/// One eye's result.
struct PipelineEye {
  std::string side, calibrated, lut;  ///< the calibrated headset file and its gaze LUT
  double median_deg = 0.0, p95_deg = 0.0, max_deg = 0.0;  ///< gaze error through the calibrated LUT
  double nominal_median_deg = 0.0, nominal_max_deg = 0.0;  ///< … and through the nominal design's
};

struct PipelineResult {
  std::vector<PipelineEye> eyes;
  double seconds = 0.0;
  nlohmann::json document;  ///< pipeline.json
};

/// Checks every input before the long work (the scenes load, the eyes differ, the tolerances and
/// targets are valid, the output folder is new or a pipeline's), then runs (or resumes); each stage's heading and
/// the steps' summaries go to `log` as they happen.
PipelineResult run_pipeline(const PipelineOptions& options, const Log& log);

}  // namespace hmd::workflow
