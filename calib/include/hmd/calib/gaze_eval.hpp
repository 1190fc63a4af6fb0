// End-to-end gaze accuracy (Stengel et al. §7 T2): the eye is posed to look at held-out display
// targets, its eye-camera frame is rendered with sensor noise, a pupil tracker (the paper's by
// default) finds the pupil,
// the gaze LUT maps it to the screen, and the result is compared with the target.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/calib/model_gaze.hpp"
#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/sim/scene.hpp"
#include "hmd/sim/sensor.hpp"
#include "hmd/tracking/pupil.hpp"

namespace hmd::calib {

/// The tracker of the simulated gaze chain (capture eye, calibrate eye, eval gaze, and so the
/// pipeline): the paper's (Alg. 1–5), on whose pupil centres docs/pipeline.md's figures rest. The
/// default (hybrid) detector is for real frames (docs/tracking.md).
tracking::TrackerOptions gaze_chain_tracker();

/// A rendered frame (sensor digital numbers) as the trackers' CV_32FC1 in [0, 1]: DN over full scale.
cv::Mat frame_from_sensor(const sim::SensorImage& image);

/// The optical-axis rotation whose visual axis reaches `target_px` on the display: Newton on
/// trace_gaze_sample with a finite-difference Jacobian, from straight ahead, to 1e-3 px. nullopt
/// when it does not converge (the target is not visible through the lens).
std::optional<Rotation> rotation_for_target(const sim::Scene& scene, const Eigen::Vector2d& target_px,
                                            const LutBuildOptions& options);

/// The simulated user looking at a display point: the eye turned by rotation_for_target (eyelids
/// following), its frame rendered at `spp` and exposed with sensor noise (`seed` for both).
struct LookingAt {
  Rotation rotation;
  sim::SensorImage image;
};
std::optional<LookingAt> render_looking_at(const sim::Scene& scene, const Eigen::Vector2d& target_px,
                                           const LutBuildOptions& options, int spp, std::uint64_t seed,
                                           int threads = 0);

/// The headset moved on the head after calibration: by `translation_mm` (HMD frame) and turned
/// about its own origin by yaw (about +y) and pitch (about +x), so the eye's centre moves by the
/// inverse in the HMD frame. Approximation: the eye's rest frame (its eyelids, torsion) is not
/// turned with it; the gaze is solved for each target all the same.
struct HeadsetSlip {
  Eigen::Vector3d translation_mm = Eigen::Vector3d::Zero();
  double yaw_deg = 0.0, pitch_deg = 0.0;
  bool any() const { return !translation_mm.isZero(0.0) || yaw_deg != 0.0 || pitch_deg != 0.0; }
};
sim::Scene slipped(const sim::Scene& scene, const HeadsetSlip& slip);

/// Where a point of the eye's side (HMD frame, mm) appears to the eye camera through the hot
/// mirror's coated face, the headset lens left out: the camera frame (+x right, +y down, +z viewing)
/// of the point's mirror image, an improper map (a reflection, det −1). The frame a pinhole eye
/// model (Świrski, pye3d) answers in; directions map by its 3×3 part.
Eigen::Matrix4d camera_from_hmd_through_mirror(const sim::Scene& scene);

struct GazeEvalOptions {
  int targets = 30;  ///< display targets, on a grid over the part of the screen the table covers
  int spp = 1;       ///< samples per pixel of each render
  std::uint64_t seed = 1;
  int threads = 0;      ///< render threads (0: every core)
  LutBuildOptions lut;  ///< as the table was built (display wavelength, pupil points)
  HeadsetSlip slip;     ///< the frames are rendered from the headset slipped by this
  /// The pupil tracker: the gaze chain's (stengel), or the default tracker for real frames (hybrid).
  tracking::TrackMethod tracker = tracking::TrackMethod::kStengel;
  std::string validate() const;
};

struct GazeTarget {
  Eigen::Vector2d target_px = Eigen::Vector2d::Zero();  ///< on the display
  Rotation rotation;                                    ///< the eye's, solved
  std::string state;                                    ///< the tracker's
  std::optional<optics::Ellipse> pupil_ellipse;         ///< tracked (px)
  std::optional<Eigen::Vector2d> pupil_px;              ///< tracked pupil centre
  /// The truth the frame was rendered with (the slipped headset's eye, HMD frame, mm).
  Eigen::Vector3d true_eye_center_in_hmd = Eigen::Vector3d::Zero();
  Eigen::Vector3d true_optical_axis_in_hmd = Eigen::Vector3d::UnitZ();
  double true_pupil_diameter_mm = 0.0;
  std::optional<Eigen::Vector2d> screen_px;             ///< through the LUT
  bool inside = false;                                  ///< the pupil centre lies inside the table
  double screen_error_px = 0.0;                         ///< ε_Screen
  /// ε_Ang: the angle between the eye's true visual axis and the LUT's view vector at the tracked
  /// pupil centre. The LUT's views come from rays traced through the lens, so this is the screen
  /// error seen from the eye, with the eye-to-screen geometry found by ray tracing.
  double angle_error_deg = 0.0;
  /// The model-based gaze's: its eye centre and pupil diameter against the truth, and whether the
  /// glints gave the centre.
  std::optional<double> eye_center_error_mm, pupil_diameter_error_mm;
  std::optional<double> optical_axis_error_deg;  ///< the model's optical axis against the truth's
  bool center_from_glints = false;
  int window_frames = 0;                 ///< ModelGaze::window_frames
  int glints_seen = 0, glints_used = 0;  ///< the tracker's glints, and those matched to LEDs
  std::string why;                       ///< why the model found no gaze
};

struct GazeEvaluation {
  std::vector<GazeTarget> targets;
  int unreachable = 0;  ///< grid points no rotation reaches (outside the lens's view)
  int lost = 0;         ///< frames in which the tracker found no pupil
  double median_deg = 0.0, p95_deg = 0.0, max_deg = 0.0, median_px = 0.0, max_px = 0.0;  ///< tracked ones
  /// The model-based gaze's only: |eye centre error| and |pupil diameter error| (mm) over its
  /// solved frames, and in how many of them the glints gave the centre (this frame's or the
  /// sequence's window).
  double center_median_mm = 0.0, center_p95_mm = 0.0, pupil_median_mm = 0.0, pupil_p95_mm = 0.0;
  int center_from_glints = 0;
};

/// `progress(done, total)` after each frame. The frames are rendered from `scene`, the truth; the
/// table may come from another headset file (a calibrated one, evaluated on the headset it models).
GazeEvaluation evaluate_gaze(const sim::Scene& scene, const gaze_lut::GazeLutIndex& lut,
                             const GazeEvalOptions& options,
                             const std::function<void(int, int)>& progress = {});
/// Several tables on the same rendered and tracked frames (the targets from the first): e.g. the
/// calibrated headset's table against the nominal one's; then, with `model`, the model-based gaze
/// (its display point and visual axis) on the same frames, as three more evaluations at the end:
/// each frame alone (ModelGazeSolver::solve), the frames in order as one recording
/// (ModelGazeSequence: the centre held at the median of the last frames' glint centres), and the
/// recording's pupils alone (PupilEyeModel: the centre refitted over the window, glints ignored).
std::vector<GazeEvaluation> evaluate_gaze(const sim::Scene& scene,
                                          const std::vector<const gaze_lut::GazeLutIndex*>& luts,
                                          const GazeEvalOptions& options,
                                          const std::function<void(int, int)>& progress = {},
                                          const ModelGazeSolver* model = nullptr);

/// The error over the display (the display's size, 8-bit RGB): each pixel coloured by the angular
/// error of its nearest tracked target (green 0° → red at 1° and above), targets marked, lost ones
/// in blue, the rest of the screen dark (like Stengel et al. Fig. 12).
cv::Mat draw_gaze_errors(const GazeEvaluation& evaluation, int width_px, int height_px);

}  // namespace hmd::calib
