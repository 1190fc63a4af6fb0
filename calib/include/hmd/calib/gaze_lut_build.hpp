// Building a gaze LUT (gaze_lut.hpp) from a headset scene: for each eye rotation, the apparent pupil
// centre the tracker will measure (the centre of the pupil ellipse solved camera → mirror → lens →
// cornea, sim/labels) and the display pixel the visual axis reaches through the lens; then the
// Delaunay triangulation of the pupil centres (OpenCV Subdiv2D). docs/lut-format.md.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/sim/scene.hpp"

namespace hmd::calib {

struct LutBuildOptions {
  int samples = 1300;                    ///< rotations drawn
  double max_eccentricity_deg = 40.0;    ///< of the optical axis from straight ahead
  double display_wavelength_nm = 550.0;  ///< the lens's index for the display's light (visible)
  int pupil_points = 64;                 ///< edge points a pupil ellipse is fitted to
  std::string validate() const;          ///< empty, or what is wrong
};

/// Rotation i of n (optical axis, degrees): a sunflower (Vogel) spiral over the disc of radius
/// max_eccentricity_deg in (yaw, pitch), i.e. even density with no rows for triangles to align on.
/// `phase` turns the spiral (0 for the table; held-out checks use another phase).
struct Rotation {
  double yaw_deg = 0.0, pitch_deg = 0.0;
};
Rotation lut_rotation(int i, int n, double max_eccentricity_deg, double phase = 0.0);
/// The scene with its eye turned to `r` and the eyelids following (sim::set_gaze).
sim::Scene posed(const sim::Scene& scene, const Rotation& r);
/// The scene without its eyelids: what trace_gaze_sample needs (the table's optics do not involve
/// the lids), and posing it is cheap (no lid mesh to blend again).
sim::Scene without_eyelids(const sim::Scene& scene);

/// The table's sample for the scene's eye as posed, or nullopt with `why` when the pupil ellipse
/// cannot be solved through the lens or the visual axis misses the lens or the display plane.
/// The visual axis is the line through the anterior cornea's centre of curvature, which meets the
/// (spherical) vertex region of the cornea normally and so leaves the eye unrefracted.
/// Where a visual axis from the eye (a point and a unit direction, HMD frame) reaches the display
/// through the spectacles (when the eye wears them) and the headset lens at `wavelength_nm`: display px
/// (centres at integers, y down); nullopt with `why` when it misses the lens or leaves it away from the
/// display.
std::optional<Eigen::Vector2d> display_point(const sim::Scene& scene, const Eigen::Vector3d& origin_in_hmd,
                                             const Eigen::Vector3d& direction_in_hmd, double wavelength_nm,
                                             std::string& why);

std::optional<gaze_lut::GazeLutSample> trace_gaze_sample(const sim::Scene& scene, const LutBuildOptions& options,
                                               std::string& why);

struct LutBuildReport {
  int requested = 0, kept = 0;
  std::vector<std::string> dropped;  ///< one line per rotation left out: its angles and why
  double seconds = 0.0;
};

/// The table for `scene` (its eye, yaw and pitch replaced by each rotation), triangulated.
/// Throws InputError when fewer than 3 rotations give samples.
gaze_lut::GazeLut build_gaze_lut(const sim::Scene& scene, std::uint64_t headset_hash, const LutBuildOptions& options,
                       LutBuildReport* report = nullptr);

/// The table against rotations it was not built from: `count` held-out rotations on the same disc
/// (the spiral turned by 1 rad), each traced exactly and queried at its exact pupil centre, so only
/// the interpolation is measured.
struct LutCheckPoint {
  Rotation rotation;
  Eigen::Vector2d pupil_px = Eigen::Vector2d::Zero();
  double screen_error_px = 0.0;  ///< |interpolated − traced| display point
  double view_error_deg = 0.0;   ///< angle between interpolated and traced visual axes
  bool inside = false;           ///< inside the table's hull
};
struct LutCheck {
  std::vector<LutCheckPoint> points;  ///< the traceable held-out rotations
  int untraceable = 0;                ///< held-out rotations with no sample (as the build drops them)
  int outside = 0;                    ///< of `points`, outside the hull (left out of the statistics)
  double median_deg = 0.0, p95_deg = 0.0, max_deg = 0.0;  ///< view error over the inside points
  double median_px = 0.0, max_px = 0.0;                   ///< screen error over the inside points
};
LutCheck check_gaze_lut(const sim::Scene& scene, const gaze_lut::GazeLutIndex& lut, const LutBuildOptions& options,
                        int count);

/// The table drawn in eye-camera space (like Stengel et al. Fig. 8k), as 8-bit RGB at the camera's
/// size: triangles in grey, samples in white, and with `check` each held-out point coloured by its
/// view error (green 0 → red at 0.2° and above; blue when outside the hull).
cv::Mat draw_gaze_lut(const gaze_lut::GazeLut& lut, const LutCheck* check = nullptr);

/// The Delaunay triangles (sample indices, counter-clockwise in the image) of points in the plane.
std::vector<std::array<std::uint32_t, 3>> delaunay_triangles(const std::vector<Eigen::Vector2d>& points);

}  // namespace hmd::calib
