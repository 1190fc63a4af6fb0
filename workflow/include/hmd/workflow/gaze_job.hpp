// `gaze`'s job: frames of one eye camera through the pupil tracker and the model-based gaze
// (calib/model_gaze.hpp, docs/gaze.md), one JSON line a frame: the eye's pose in the HMD frame,
// its pupil diameter, the visual axis and the display point.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "hmd/calib/model_gaze.hpp"

namespace hmd::workflow {

struct GazeJob {
  std::vector<std::string> images;     ///< frames of one recording, in order
  std::string headset;                 ///< the (calibrated) headset the frames were taken with …
  std::vector<std::string> overrides;  ///< … with these overrides
  std::string method = "hybrid";       ///< the pupil tracker: hybrid or stengel
  bool frames_alone = false;           ///< each frame alone, not as a recording (ModelGazeSequence)
  int window = 15;                     ///< frames whose centres a recording's centre is the median of
  calib::ModelGazeOptions options;
  bool quiet = false;                  ///< no progress on stderr
};

/// Checks the options, the headset and every frame (readable, the headset camera's size) before
/// any work; then hands each frame's JSON line (no newline) to `line`, in order.
void gaze_frames(const GazeJob& job, const std::function<void(const std::string& line)>& line);

}  // namespace hmd::workflow
