// `gaze`'s job: frames of one eye camera through the pupil tracker and the model-based gaze
// (calib/model_gaze.hpp, docs/gaze.md), one JSON line a frame: the eye's pose in the HMD frame,
// its pupil diameter, the visual axis and the display point.
#pragma once

#include <functional>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "hmd/calib/model_gaze.hpp"
#include "hmd/calib/pupil_eye_model.hpp"
#include "hmd/tracking/pupil.hpp"

namespace hmd::workflow {

/// The pupil tracker as the gaze jobs run it on a headset's eye-camera frames: hybrid or stengel
/// (ParameterError("method") otherwise), the lens mask's centroid as where the eye is expected.
class HeadsetFrameTracker {
 public:
  HeadsetFrameTracker(const sim::Scene& headset, const std::string& method);
  /// InputError naming the frame unless it reads and is the headset camera's size.
  void check(const std::string& path, const std::string& headset_file) const;
  tracking::PupilResult track(const std::string& path) const;
  /// The tracked pupil ellipse and glint centres (the result must have an ellipse).
  static calib::GazeObservation observation(const tracking::PupilResult& tracked);

 private:
  cv::Size size_;
  std::vector<std::uint8_t> mask_bytes_;
  cv::Mat mask_;
  tracking::TrackerOptions options_;
};

struct GazeJob {
  std::vector<std::string> images;     ///< frames of one recording, in order
  std::string headset;                 ///< the (calibrated) headset the frames were taken with …
  std::vector<std::string> overrides;  ///< … with these overrides
  std::string user;                    ///< the user's eye (calibrate gaze -o), empty: the headset's eye
  std::string method = "hybrid";       ///< the pupil tracker: hybrid or stengel
  bool frames_alone = false;           ///< each frame alone, not as a recording (ModelGazeSequence)
  /// The recording's pupils alone, glints ignored: the centre refitted over the window's pupil
  /// contours (calib::PupilEyeModel), for frames without usable glints.
  bool pupils_only = false;
  int window = 15;  ///< frames whose glint centres the centre is the median of, or whose pupils it is refitted from
  calib::ModelGazeOptions options;
  bool quiet = false;                  ///< no progress on stderr
};

/// Checks the options, the headset and every frame (readable, the headset camera's size) before
/// any work; then hands each frame's JSON line (no newline) to `line`, in order.
void gaze_frames(const GazeJob& job, const std::function<void(const std::string& line)>& line);

}  // namespace hmd::workflow
