// `track`'s job: frames of one camera through a pupil tracker, one JSON line a frame
// (docs/tracking.md), and the lens mask of a scene or a calibration frame.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hmd/tracking/pupil.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

struct TrackJob {
  std::vector<std::string> images;     ///< frames of one camera, in order
  std::string lens_mask;               ///< a mask file (empty: the whole frame for hybrid, else from the first frame)
  std::string method = "hybrid";       ///< hybrid, stengel, starburst or threshold
  bool sequence = false;               ///< hybrid: the frames are one recording (tracking::PupilSequence)
  bool candidates = false;             ///< hybrid: every candidate with its confidence's features
  std::optional<double> min_confidence;  ///< hybrid: below it a frame is no_pupil (default 0.5)
  std::optional<Eigen::Vector2d> eye_center;  ///< stengel: p_E (default: the mask's centroid)
  std::string headset;                 ///< stengel: the shape prior from this headset's optics …
  std::vector<std::string> overrides;  ///< … with these overrides
  std::string overlay;                 ///< a directory (created) for each frame with the result drawn
  bool quiet = false;                  ///< no progress on stderr (core::Progress: frames done, rate, ETA)
};

/// Checks every option and every frame (readable, one size) before tracking any; then tracks each
/// frame in order and hands its JSON line (no newline) to `line`. Returns the method's name.
std::string track_frames(const TrackJob& job, const std::function<void(const std::string& line)>& line);

/// The lens mask M_L (CV_8UC1 0/255) of a scene (the pixels that see the eye through the lens) or of
/// a frame with the lens lit (eroded by `margin_px`), written to `output` as a PNG. Exactly one of
/// `scene` and `from_image` is given. The report's document: the mask's size and lens pixels.
StepReport write_lens_mask(const std::string& scene, const std::vector<std::string>& overrides, const std::string& from_image,
                           int margin_px, const std::string& output);

}  // namespace hmd::workflow
