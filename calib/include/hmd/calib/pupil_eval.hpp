// The pupil-tracking evaluation set (rendered from a headset scene with exact labels) and the
// metrics of Stengel et al. 2015 Table 2 computed from tracker output against those labels.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmd/calib/ellipse_fit.hpp"

namespace hmd::calib {

/// One frame of the evaluation set: its directory name and the scene overrides that make it.
struct EvalFramePlan {
  std::string id;                      ///< "frame_0000", …
  std::vector<std::string> overrides;  ///< `--set` assignments (docs/tracking.md lists the ranges)
  std::uint64_t seed = 0;              ///< the render and sensor-noise seed
};

/// `count` frames drawn with a fixed seed: gaze uniform over a disc of 36° eccentricity, pupil
/// diameter 2–8 mm, eyelid openness 15 % closed (0–0.08), 25 % partly closed (0.25–0.6), 60 % open
/// (0.65–1), exposure ×0.7–1.3, iris pattern per frame, and shot and read noise.
std::vector<EvalFramePlan> plan_pupil_eval_set(int count, std::uint64_t seed);

struct EvalSetOptions {
  int frames = 500;
  std::uint64_t seed = 1;
  int spp = 1;
  int threads = 0;  ///< 0: all cores
};
/// Renders the planned frames of the scene into `dir`/<id>/ (hmdsim render's four files, without
/// the EXR), the scene's lens mask into `dir`/lens_mask.png and the plan into `dir`/plan.json.
/// Frames whose labels.json exists are kept (so an interrupted run resumes). Throws InputError for
/// a bad scene, option or directory before rendering. `progress(done, total)` after each frame.
void generate_pupil_eval_set(const std::string& scene_file, const std::string& dir,
                             const EvalSetOptions& options,
                             const std::function<void(int, int)>& progress = {});

/// Metrics over one ground-truth state.
struct StateMetrics {
  int frames = 0;
  int with_ellipse = 0;           ///< the tracker gave an ellipse
  double mean_position_px = 0.0;  ///< ε_Pos over frames with an ellipse
  double median_position_px = 0.0;
  double mean_size_px = 0.0;  ///< ε_Size: |Δ semi-major| + |Δ semi-minor|, same frames
  double detected_2px = 0.0, detected_5px = 0.0, detected_10px = 0.0;  ///< fractions of `frames`
  int state_agrees = 0;  ///< tracker state equal to the ground-truth state
};

/// Partially occluded frames are also split by visible fraction into this many equal bins over
/// [sim::kClosedBelow, 1]; bin b spans visibility_bin_edge(b) … visibility_bin_edge(b + 1).
inline constexpr int kVisibilityBins = 3;
double visibility_bin_edge(int b);

struct PupilEvaluation {
  std::string method;
  StateMetrics visible, occluded, open;  ///< open = visible + occluded
  std::array<StateMetrics, kVisibilityBins> occluded_by_visibility;
  int closed_frames = 0, closed_detected = 0;  ///< closed frames and those the tracker called closed
  int open_called_closed = 0;
  int hidden_frames = 0,
      hidden_without_ellipse = 0;  ///< pupil under a lid of an open eye; no ellipse is right
  int unlabelled = 0;  ///< frames without a label ellipse (pupil cut by the lens aperture): skipped
  double mean_time_ms = 0.0, max_time_ms = 0.0;
};

/// Reads `hmdsim track` output (one JSON object a line) and matches each `image` X/<id>/image.png to
/// `labels_dir`/<id>/labels.json and mask.png; the ground-truth state is sim::pupil_visibility's.
/// Throws InputError naming the file and line for malformed input, a missing label or mask file, or
/// mixed methods.
PupilEvaluation evaluate_pupil_results(const std::string& results_file, const std::string& labels_dir);

nlohmann::json to_json(const PupilEvaluation& e);
/// The Table 2 style summary, one method.
std::string format_evaluation(const PupilEvaluation& e);

}  // namespace hmd::calib
