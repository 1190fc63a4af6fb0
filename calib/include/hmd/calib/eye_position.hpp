// Step 6 of the headset calibration (paper §4.2, "Eye calibration"): the eye's 3D position, and so its
// distance to the lens, from the corneal glints of the LED ring.
// 1. Registration: the user looks at a marker on the display; the marker moves by α·D·(c_g − c_p),
//    c_g the glint ring's centre and c_p the pupil centre in the eye-camera image (D maps image px to
//    display px), until the glints ring the pupil: the eye then looks along the camera's (mirrored)
//    axis, the "characteristic" gaze.
// 2. The glint LUT: for eye positions on a grid round the nominal one, the characteristic gaze solved
//    on exact labels (sim/labels) and the glint ring's centre and diameter there, measured on a
//    render as in a capture (a file, "hmdsim.glint-lut/1", docs/calibration.md).
// 3. The measured centre and diameter, inverted through a polynomial fitted to the LUT, give the
//    position.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/calib/pupil.hpp"

namespace hmd::calib {

using optics::Vec3;

/// What the registration and the LUT compare: the glint ring's ellipse centre and diameter (the sum
/// of its semi-axes) and the pupil centre, px.
struct GlintFeatures {
  Vec2 glint_center_px = Vec2::Zero();
  double glint_diameter_px = 0.0;
  Vec2 pupil_center_px = Vec2::Zero();
  int glints = 0;
  /// The glints' RMS distance from the ring ellipse and how many lie on it (within 1.5 px); 0 for
  /// exact labels.
  double ring_rms_px = 0.0;
  int ring_glints = 0;
};

/// From exact labels: the ellipse through the visible glints and the apparent pupil ellipse's centre.
/// nullopt when fewer than 5 glints are visible or the pupil ellipse is not solved.
std::optional<GlintFeatures> label_glint_features(const sim::Scene& scene);
/// From a frame as the sensor gave it (CV_32FC1, DN over full scale, not gain-normalised, so that a
/// table's rendered windows and a whole captured frame are measured alike) and its pupil ellipse:
/// the ring (glint_ring_ellipse) through the glints (detect_glints, t_G = 0.9) within 2.5 pupil
/// radii, at least 60 px, of the pupil centre, each centre refined on a fixed 7 × 7 window
/// (docs/calibration.md). nullopt without a ring.
std::optional<GlintFeatures> frame_glint_features(const cv::Mat& frame, const Ellipse& pupil);
/// The scene's glint ring as frame_glint_features measures it on a noise-free render (`spp`) of the
/// window round its label glints, with the label pupil ellipse.
std::optional<GlintFeatures> rendered_glint_features(const sim::Scene& scene, int spp);

/// The characteristic gaze of the scene's eye: the rotation at which the glint ring's centre is the
/// pupil centre, by Newton on label_glint_features (finite differences, 0.01°) to 1e-3 px.
struct CharacteristicGaze {
  Rotation rotation;
  GlintFeatures features;
};
std::optional<CharacteristicGaze> characteristic_gaze(const sim::Scene& scene);

// --- The registration loop --------------------------------------------------------------------

/// D of the marker step: display px per image px of the pupil centre, at the straight-ahead gaze of
/// the model's eye (central differences of trace_gaze_sample over ±0.5° of yaw and pitch).
Eigen::Matrix2d display_from_image_step(const sim::Scene& model, const LutBuildOptions& options = {});

struct RegistrationOptions {
  double alpha = 0.8;          ///< of the step α·D·(c_g − c_p)
  double tolerance_px = 0.25;  ///< converged when |c_g − c_p| is below this
  int max_iterations = 20;
  std::string validate() const;
};

struct RegistrationStep {
  Vec2 marker_px = Vec2::Zero();
  std::optional<GlintFeatures> features;  ///< empty when the frame gave no glint ring or pupil
};

struct Registration {
  std::vector<RegistrationStep> steps;  ///< the last is the registered frame when converged
  bool converged = false;
};

/// Runs the loop from `start_px`. `look(marker_px, step)` shows the marker, lets the eye settle and
/// returns the frame's features (a real headset grabs a camera frame; the simulator renders one).
/// Stops when a frame has no features (the last step says so).
Registration register_eye(const std::function<std::optional<GlintFeatures>(const Vec2&, int)>& look,
                          const Eigen::Matrix2d& display_from_image, const Vec2& start_px,
                          const RegistrationOptions& options = {});

// --- The glint LUT ----------------------------------------------------------------------------

struct GlintLutOptions {
  double half_range_xy_mm = 3.0, half_range_z_mm = 4.0;  ///< offsets of the eye centre round the nominal
  double step_xy_mm = 1.5, step_z_mm = 2.0;
  /// > 0: each node's glint ring is measured on a render (rendered_glint_features) at this many
  /// samples per pixel, as the captures are, so the centroids' bias cancels; 0: the exact labels.
  int render_spp = 4;
  std::string validate() const;
};

struct GlintLutNode {
  Vec3 offset_mm = Vec3::Zero();  ///< the eye centre's offset from the nominal one (HMD frame)
  Rotation rotation;              ///< the characteristic gaze
  GlintFeatures features;         ///< there
};

struct GlintLut {
  std::uint64_t headset_hash = 0;  ///< gaze_lut::headset_file_hash() of the headset it was built from
  Vec3 nominal_eye_center_mm = Vec3::Zero();
  GlintLutOptions grid;
  std::vector<GlintLutNode> nodes;   ///< the grid's nodes that have a characteristic gaze
  std::vector<std::string> dropped;  ///< the others, with why
};

/// Builds the table for the headset's eye (its eyelids left out: the glints do not involve them);
/// `progress(done, total)` after each node. Throws InputError when fewer nodes succeed than twice the
/// fitted polynomial's terms (70 for degree 4).
GlintLut build_glint_lut(const sim::Scene& scene, std::uint64_t headset_hash, const GlintLutOptions& options,
                         const std::function<void(int, int)>& progress = {});

/// The table as its file's JSON text, and back (strict: InputError naming the file and field; a
/// hash other than `expected_hash`, when given, is refused).
std::string encode_glint_lut(const GlintLut& lut);
GlintLut read_glint_lut(const std::string& path, std::optional<std::uint64_t> expected_hash = std::nullopt);

struct EyeLocation {
  Vec3 eye_center_mm = Vec3::Zero();  ///< the eye's rotation centre, HMD frame
  /// Along the lens axis, from the lens's eye-side vertex to the corneal apex of the eye looking
  /// along that axis: (centre − vertex)·(−axis) − the eye's apex distance.
  double eye_to_lens_mm = 0.0;
  double feature_residual_px = 0.0;  ///< |model(centre) − measured| over centre x, y and diameter
  double model_rms_px = 0.0;         ///< the polynomial's RMS misfit over the table's nodes
  bool inside = false;               ///< within the table's grid
  /// 1σ, to first order through the table's inverse: the ring's centre and diameter uncertain by
  /// ring_rms·√(2/n) and 2·ring_rms/√n (a circle fit to n points), plus the table's misfit on each.
  Vec3 eye_center_sd_mm = Vec3::Zero();
  double eye_to_lens_sd_mm = 0.0;
};

/// Inverts the table at the measured features of a registered frame (Gauss–Newton on a least-squares
/// polynomial of total degree 4 in the offsets, lower on grids with fewer than 5 nodes an axis, from
/// the nearest node, kept within the grid and half a step beyond). `headset` gives the lens pose and apex
/// distance.
EyeLocation locate_eye(const GlintLut& lut, const GlintFeatures& measured, const sim::Scene& headset);

/// The table against eye positions it was not built from: `count` uniform random offsets within its
/// grid (seeded), each solved (characteristic_gaze) and measured as the table's nodes were (labels or
/// render), then located through the table, so only the table's interpolation is measured.
struct GlintLutCheck {
  int checked = 0, untraceable = 0;
  double median_mm = 0.0, max_mm = 0.0;  ///< |located − true| eye centre
  double max_z_mm = 0.0;                 ///< of its z component
};
GlintLutCheck check_glint_lut(const sim::Scene& scene, const GlintLut& lut, int count,
                              std::uint64_t seed = 1);

/// eye_to_lens_mm for an eye centre in a headset.
double eye_to_lens_distance(const sim::Scene& headset, const Vec3& eye_center_mm);

}  // namespace hmd::calib
