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

#include "hmd/tracking/ellipse_fit.hpp"

namespace hmd::calib {

using optics::Ellipse;
using optics::Vec2;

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
  double mean_position_5px = 0.0;  ///< ε_Pos over the ellipses within 5 px (the detections)
  /// The detections' mean offset from the truth (detected − true, px): a shared offset is a
  /// convention between the truth and the image (a half-pixel, a field shift), not the tracker's.
  Vec2 mean_offset_px = Vec2::Zero();
  int sized = 0;                   ///< frames with an ellipse whose truth has axes (a table may give a centre only)
  double mean_size_px = 0.0;       ///< ε_Size: |Δ semi-major| + |Δ semi-minor| over the `sized` frames
  double detected_2px = 0.0, detected_5px = 0.0, detected_10px = 0.0;  ///< fractions of `frames`
  int state_agrees = 0;  ///< tracker state equal to the ground-truth state
};

/// Partially occluded frames are also split by visible fraction into this many equal bins over
/// [sim::kClosedBelow, 1]; bin b spans visibility_bin_edge(b) … visibility_bin_edge(b + 1).
inline constexpr int kVisibilityBins = 3;
double visibility_bin_edge(int b);

/// How well the tracker's confidence predicts a right answer: of the ellipses reported with a
/// confidence in [lo, hi), the share within 5 px of a true pupil.
struct ConfidenceBin {
  double lo = 0.0, hi = 0.0;
  int ellipses = 0;
  double mean_confidence = 0.0, within_5px = 0.0;
};
inline constexpr int kConfidenceBins = 5;

struct PupilEvaluation {
  std::string method;
  std::string truth;  ///< "rendered labels" or "table"
  StateMetrics visible, occluded, open;  ///< open = visible + occluded
  std::array<StateMetrics, kVisibilityBins> occluded_by_visibility;
  int closed_frames = 0, closed_detected = 0;  ///< closed frames and those the tracker called closed
  int closed_without_ellipse = 0;  ///< closed frames given no ellipse (`closed` or `no_pupil`)
  int open_called_closed = 0;
  int hidden_frames = 0,
      hidden_without_ellipse = 0;  ///< pupil under a lid of an open eye; no ellipse is right
  int unlabelled = 0;  ///< frames without a label ellipse (pupil cut by the lens aperture): skipped
  int untracked = 0;   ///< table rows no result names (a subset may be tracked)
  double mean_time_ms = 0.0, max_time_ms = 0.0;
  std::array<ConfidenceBin, kConfidenceBins> reliability;
  /// Expected calibration error: Σ over bins of |mean confidence − share within 5 px|, weighted by
  /// the bin's share of the ellipses.
  double calibration_error = 0.0;
};

/// Reads `hmdsim track` output (one JSON object a line) and matches each `image` X/<id>/image.png to
/// `labels_dir`/<id>/labels.json and mask.png; the ground-truth state is sim::pupil_visibility's.
/// Throws InputError naming the file and line for malformed input, a missing label or mask file, or
/// mixed methods.
PupilEvaluation evaluate_pupil_results(const std::string& results_file, const std::string& labels_dir);

/// The same metrics against a ground-truth table (docs/tracking.md, "Real frames"): a CSV file
/// `image_path,cx,cy,major,minor,angle_deg[,state]` with image paths relative to the table's
/// folder, full axes in px, pixel centres at integers, an empty cx for a frame without a pupil and
/// `state` one of visible, partially_occluded, closed (or empty). Results are matched to rows by the
/// image's path. Here `closed_detected` counts the no-pupil frames answered without an ellipse
/// (closed or no_pupil). Throws InputError naming the file and line for a malformed row, a result
/// whose image is not in the table, or mixed methods.
PupilEvaluation evaluate_pupil_results_against_table(const std::string& results_file,
                                                     const std::string& table_file);

nlohmann::json to_json(const PupilEvaluation& e);
/// The Table 2 style summary, one method.
std::string format_evaluation(const PupilEvaluation& e);

}  // namespace hmd::calib
