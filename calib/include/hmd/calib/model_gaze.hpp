// Per-frame, model-based gaze (docs/gaze.md): the eye's pose in the HMD frame (rotation centre and
// optical-axis yaw, pitch) and its pupil radius, solved from one eye-camera frame's pupil ellipse
// and corneal glints through the headset's exact optics. Each image point is traced back once,
// camera → hot mirror → headset lens; the eye's part (reflection off, refraction through the
// anterior and posterior cornea, the pupil plane) follows the pose being solved. The glints fix the
// cornea and so the eye's centre; without enough of them the centre is held at a prior (the last
// frames', or the headset's calibrated eye) and the pupil alone gives the rotation.
#pragma once

#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "hmd/optics/ellipse.hpp"
#include "hmd/sim/scene.hpp"

namespace hmd::calib {

struct ModelGazeOptions {
  int pupil_points = 32;                 ///< points taken round the detected pupil ellipse
  int min_glints = 3;                    ///< matched glints needed to solve the eye's centre too
  double match_deg = 6.0;                ///< a glint's reflected ray must point this close to its LED
  double glint_sigma_deg = 0.5;          ///< 1σ of a glint's reflected direction (its weight)
  double pupil_sigma_mm = 0.02;          ///< 1σ of a pupil point's distance from the pupil's rim
  /// A glint solution's centre further from the prior is refused (and a PupilEyeModel refit's
  /// further from its start).
  double max_center_shift_mm = 4.0;
  double display_wavelength_nm = 550.0;  ///< the lens's index for the display point of the gaze
  /// Ablations (docs/gaze.md: what the model's physics is worth): the headset lens left out of the
  /// traced-back rays, or the cornea's refraction left out of the pupil's (straight to its plane).
  bool through_lens = true;
  bool corneal_refraction = true;
  std::string validate() const;          ///< empty, or the field and the rule it broke
};

/// What one frame gives: the pupil ellipse and the glint centres (px, pixel centres at integers).
struct GazeObservation {
  optics::Ellipse pupil;
  std::vector<optics::Vec2> glints_px;
};

struct ModelGaze {
  bool solved = false;
  std::string why;                                           ///< when not solved
  bool center_from_glints = false;                           ///< false: the centre was held at the prior
  optics::Vec3 eye_center_in_hmd = optics::Vec3::Zero();     ///< rotation centre, mm
  optics::Vec3 cornea_center_in_hmd = optics::Vec3::Zero();  ///< anterior cornea's vertex centre, mm
  optics::Vec3 pupil_center_in_hmd = optics::Vec3::Zero();   ///< mm
  optics::Vec3 optical_axis = optics::Vec3::UnitZ();         ///< unit, out of the eye (HMD frame)
  optics::Vec3 visual_axis = optics::Vec3::UnitZ();          ///< unit, out of the eye (HMD frame)
  double yaw_deg = 0.0, pitch_deg = 0.0;                     ///< of the optical axis (Fick, as sim::Eye)
  double pupil_diameter_mm = 0.0;
  std::optional<optics::Vec2> display_px;  ///< where the visual axis meets the display through the lens
  std::vector<int> glint_led;              ///< per observed glint, its LED or −1 (not used)
  int glints_used = 0;
  double glint_rms_deg = 0.0, pupil_rms_mm = 0.0;  ///< residuals at the solution
  /// In a sequence: this frame's own centre from its glints (when they gave one), and how many
  /// frames the held centre comes from (ModelGazeSequence: earlier frames' glint centres, their
  /// median; PupilEyeModel: the window's pupils, refitted; 0: the frame's own answer or the prior).
  std::optional<optics::Vec3> frame_center_in_hmd;
  int window_frames = 0;
};

/// The solver for one headset (a nominal or calibrated scene): its eye supplies the user's model
/// (cornea, pupil depth, apex distance, kappa) and, by default, the prior eye centre. Thread-safe.
class ModelGazeSolver {
 public:
  ModelGazeSolver(const sim::Scene& headset, ModelGazeOptions options = {});
  /// `prior_center_in_hmd`: where the eye's centre was (last frames); default the headset's eye.
  /// `hold_center`: keep the centre there and solve the rotation and pupil from the pupil alone.
  /// `held_at_prior`: receives that held answer too (the solve's start, computed anyway).
  ModelGaze solve(const GazeObservation& observation,
                  const std::optional<optics::Vec3>& prior_center_in_hmd = std::nullopt,
                  bool hold_center = false, ModelGaze* held_at_prior = nullptr) const;
  const sim::Scene& headset() const { return headset_; }
  const ModelGazeOptions& options() const { return options_; }
  /// An image point's ray traced back through the hot mirror and the headset lens (HMD frame, mm),
  /// towards the eye; nullopt when it leaves the optics.
  std::optional<optics::Ray> eye_side_ray(const optics::Vec2& px) const;
  /// The eye-side rays of `options().pupil_points` points round a pupil ellipse (those that trace).
  std::vector<optics::Ray> pupil_rays(const optics::Ellipse& pupil) const;
  /// The cornea's surfaces in the eye's system frame, without their rim: both (the pupil's rays;
  /// none when the refraction is ablated), or the anterior alone (the glints).
  const optics::Chain& cornea_refraction() const { return cornea_refract_; }
  const optics::Chain& cornea_reflection() const { return cornea_reflect_; }
  const std::vector<optics::Vec3>& leds_in_hmd() const { return leds_in_hmd_; }

 private:
  sim::Scene headset_;  ///< without eyelids
  ModelGazeOptions options_;
  optics::Chain camera_side_;                      ///< hot mirror and headset lens, HMD frame
  optics::Chain cornea_refract_, cornea_reflect_;  ///< the eye's surfaces, its system frame
  std::vector<optics::Vec3> leds_in_hmd_;
};

/// The frames of one recording in order. The gaze is solved from the pupil with the centre held at
/// the component-wise median of the last `window` earlier frames' centres (a headset slips slowly,
/// the median ignores a frame's wrong matching, and the pupil alone is less noisy than the
/// glints); each frame's glints give its own centre for the frames after it, from that median as
/// the prior. Until 3 frames have given a centre, a frame's gaze is its own (ModelGazeSolver::solve).
class ModelGazeSequence {
 public:
  explicit ModelGazeSequence(const ModelGazeSolver& solver, int window = 15);
  ModelGaze track(const GazeObservation& observation);

 private:
  const ModelGazeSolver& solver_;
  int window_;
  std::deque<optics::Vec3> centers_;
};

}  // namespace hmd::calib
