// The pipeline's record of a run (docs/pipeline.md, "The report"): report.html, the true-versus-
// recovered table and pipeline.json. Internal to hmd::workflow.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmd/sim/built_headset.hpp"
#include "hmd/workflow/pipeline.hpp"

namespace hmd::workflow {

/// One eye's run: its files and results.
struct EyeRun {
  std::string side, nominal, truth, calibrated;
  std::filesystem::path dir;
  nlohmann::json deviations;
  std::vector<sim::ComparedValue> compared;
  std::vector<std::pair<std::string, std::string>> samples;  ///< labels.png and caption
  nlohmann::json gaze;       ///< gaze_eval.json (with the model-based gaze)
  nlohmann::json gaze_slip;  ///< gaze_eval.json of the frames after a slip
  nlohmann::json user;       ///< the drawn user's calibration (user.json)
  nlohmann::json gaze_user;  ///< gaze_eval.json of the drawn user's frames after the slip
  /// distortion_eval.json of the calibrated and of the nominal design's display correction
  nlohmann::json distortion, distortion_nominal;
};

/// A calibration goal (docs/calibration.md): a recovered quantity passes when |recovered − true| ≤
/// `limit` (`relative`: a fraction of the true value).
struct Goal {
  double limit = 0.0;
  bool relative = false;
};

/// The goals of the gaze evaluation (docs/lut-format.md): median and 95th percentile, degrees.
inline constexpr double kGazeMedianGoalDeg = 0.3, kGazeP95GoalDeg = 1.0;

/// Writes report.html, true_vs_recovered.csv and pipeline.json into `options.output`; returns
/// pipeline.json's document. `stages` holds {"stage", "seconds"} per stage.
nlohmann::json write_pipeline_report(const std::vector<EyeRun>& eyes, const PipelineOptions& options,
                                     const nlohmann::json& stages, double seconds);

}  // namespace hmd::workflow
