// The 3D eye model from pupil-contour trajectories (Świrski and Dodgson 2013; Cao et al.): the eye's
// rotation centre refitted, without supervision and without glints, from the pupil contours of a
// sliding window of frames. Where Świrski unprojects each ellipse to a circle in a pinhole camera
// and pye3d corrects the cornea's refraction by a regression afterwards, every contour point here
// is traced back exactly through the hot mirror and the headset lens (ModelGazeSolver) and refracted
// by the cornea of the pose being fitted: one joint fit of the shared centre and of each frame's yaw,
// pitch and pupil radius (docs/gaze.md, "Pupils alone").
#pragma once

#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "hmd/calib/model_gaze.hpp"

namespace hmd::calib {

struct PupilEyeModelOptions {
  int window = 30;               ///< frames whose pupils the centre is refitted from
  int min_frames = 6;            ///< frames needed before the first refit (until then: the prior)
  /// A refit every this many frames after the first (a headset slips over seconds, not frames;
  /// a refit costs about 1 ms a window frame, bench/gaze_bench).
  int refit_every = 5;
  /// The window's gaze must spread this far (the largest angle between two of its optical axes)
  /// for a refit: a fixation's pupils alone do not place the centre.
  double min_spread_deg = 8.0;
  double prior_sigma_mm = 5.0;   ///< 1σ of a weak pull to the starting centre (a headset's slip)
  double huber_sigma = 3.0;      ///< pupil points further off than this many σ count less
  /// A frame whose contour's rms misfit exceeds this many times the window's median is left out
  /// of the refit: its ellipse is the tracker's mistake.
  double outlier_ratio = 3.0;
  std::string validate() const;  ///< empty, or the field and the rule it broke
};

/// Frames of one recording in order, glints ignored. Each frame's gaze is its pupil's at the
/// centre refitted over the window (or at the start centre until the window can place it).
class PupilEyeModel {
 public:
  /// `start_center_in_hmd`: the centre before any refit; default the solver's headset eye's.
  explicit PupilEyeModel(const ModelGazeSolver& solver, PupilEyeModelOptions options = {},
                         const std::optional<optics::Vec3>& start_center_in_hmd = std::nullopt);
  PupilEyeModel(ModelGazeSolver&&, PupilEyeModelOptions = {}, const std::optional<optics::Vec3>& = {}) = delete;
  /// The frame's gaze at the window's centre; `window_frames` is how many frames the last refit
  /// used (its outliers left out; 0 before the first).
  ModelGaze track(const GazeObservation& observation);
  const optics::Vec3& center_in_hmd() const { return center_; }
  bool refitted() const { return refits_ > 0; }
  int outliers() const { return outliers_; }  ///< frames the last refit that took left out

 private:
  struct Frame {
    std::vector<optics::Ray> rays;  ///< its contour points' rays, traced back to the eye's side
    double angles[2];               ///< yaw, pitch (rad), the last fit's
    double radius;                  ///< pupil radius (mm), the last fit's
  };
  /// The joint fit over the window; false (centre kept) when it fails or runs off.
  bool refit();
  double spread_rad() const;

  const ModelGazeSolver& solver_;
  PupilEyeModelOptions options_;
  optics::Vec3 start_, center_;
  std::deque<Frame> frames_;
  int refits_ = 0;        ///< refits that took
  int refit_frames_ = 0;  ///< the frames the last of them used
  int outliers_ = 0;      ///< and those it left out
  int since_attempt_;     ///< frames tracked since the last attempt (starts at refit_every)
};

}  // namespace hmd::calib
