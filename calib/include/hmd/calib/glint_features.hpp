// The glint ring and the pupil centre that calibration step 6 compares (docs/calibration.md, "Eye
// position"): from exact labels, from a frame, from a render; and the characteristic gaze, at which
// the glint ring's centre is the pupil centre.
#pragma once

#include <optional>

#include <opencv2/core.hpp>

#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/optics/ellipse.hpp"

namespace hmd::calib {

using optics::Ellipse;
using optics::Vec2;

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

}  // namespace hmd::calib
