// Step 5 of the headset calibration (paper §4.2, "Lens-holder localization"): the lens holder's pose,
// and so the lens's, from the eye camera's view of the white reflective ring on the holder's display
// face, seen in the hot mirror with only the LEDs beside the camera on. The image is thresholded, the
// ring's edges are located to sub-pixel precision, and the ring model (two circles of CAD-known radii
// in the holder's face plane) is fitted by analysis-by-synthesis: Ceres moves the lens until the
// synthesised edges, projected through the mirror into the calibrated camera, lie on the measured ones.
// The ellipses through the measured and synthesised edges (the paper's centre, size and eccentricity)
// are reported. The camera (steps 1–2) and mirror (step 2) are fixed at their calibrated values.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "hmd/tracking/ellipse_fit.hpp"
#include "hmd/optics/camera.hpp"

namespace hmd::calib {

using optics::Ellipse;
using optics::Vec2;

using optics::Vec3;

/// A sub-pixel point on the edge of a bright region, with the unit image gradient (towards bright).
struct EdgePoint {
  Vec2 pixel = Vec2::Zero();
  Vec2 towards_bright = Vec2::Zero();
};

/// The reflective ring's edge points in an 8-bit grey image: the largest region brighter than half
/// the Otsu threshold, its contour points (every 2nd), each moved along the image gradient to where a
/// ±4 px profile crosses the midpoint of its darkest and brightest values. Points within 3 px of the
/// border or with less than 20 levels of contrast are left out. Empty when no region of 500 px exists.
std::vector<EdgePoint> ring_edge_points(const cv::Mat& grey);

/// What the camera sees the ring in, and the ring in the lens frame (eye-side vertex at 0, +z towards
/// the display, mm): the holder's reflective annulus at z = face_z.
struct HolderView {
  optics::Camera camera;
  optics::Pose hmd_from_camera = optics::Pose::Identity();
  optics::Pose hmd_from_mirror = optics::Pose::Identity();  ///< coated face z = 0, normal +z
  double face_z = 12.0, inner_radius = 19.5, outer_radius = 23.5;
};

/// The lens pose as the scene gives it: eye-side vertex (HMD mm) and yaw, pitch (rad), with the axis
/// (lens +z) = (−sin yaw cos pitch, −sin pitch, −cos yaw cos pitch). Roll does not change the ring.
struct LensPlacement {
  Vec3 vertex = Vec3::Zero();
  double yaw = 0.0, pitch = 0.0;
  Vec3 axis() const;
  Vec3 ring_center(double face_z) const { return vertex + face_z * axis(); }
  optics::Pose hmd_from_lens() const;
  static LensPlacement from_pose(const optics::Pose& hmd_from_lens);
};

/// The image of the ring circle of `radius` (mm) at `samples` evenly spaced angles; points that do not
/// project in front of the camera are left out (the mirror is taken as unbounded).
std::vector<Vec2> project_ring(const HolderView& view, const LensPlacement& lens, double radius, int samples);

struct RingEllipses {
  tracking::EllipseFit measured, synthesised;  ///< through the edge points, and their model counterparts
};

struct LensHolderFit {
  LensPlacement lens;
  /// 1σ from the solver's covariance scaled by the residual variance (the camera's and mirror's own
  /// errors are not included): of the ring centre and the eye-side vertex (mm), yaw and pitch (deg).
  Vec3 ring_center_sd_mm = Vec3::Zero(), vertex_sd_mm = Vec3::Zero();
  double yaw_sd_deg = 0.0, pitch_sd_deg = 0.0;
  double rms_px = 0.0;  ///< of the edge points' distances to the synthesised edges
  int inner_points = 0, outer_points = 0;
  int rejected_points = 0;  ///< edge points on neither circle (the mirror's rim, glare)
  int syntheses = 0;        ///< synthesised edge points, with derivatives or without (no renders)
  std::array<RingEllipses, 2> ellipses;  ///< inner, outer
  std::vector<EdgePoint> inner, outer;   ///< the points used
  double seconds = 0.0;
};

/// Fits the lens placement to the edge points, from `start` (the nominal, CAD placement). Points are
/// assigned to the inner or outer circle by where their ray meets the ring plane (within 1 mm, then
/// 0.3 mm of the circle, and with the gradient pointing into the ring), and the fit is repeated until the
/// assignment stops changing. Throws InputError with fewer than 20 points on either circle.
LensHolderFit fit_lens_holder(const std::vector<EdgePoint>& edges, const HolderView& view,
                              const LensPlacement& start);

}  // namespace hmd::calib
