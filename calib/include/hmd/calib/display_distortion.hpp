// The display correction of a headset scene (docs/distortion.md): for each display point and colour,
// the exact chief ray from the eye's real pupil centre out through the cornea, the headset lens and
// the hot mirror's substrate to the panel, solved for the display point; its direction between eye
// and lens is what the rendered view must show there. From those: the correction mesh, the view's
// field of view, the Panotools fit, meshes over eye rotations, and their residuals against the
// exact trace of a (possibly different, e.g. the built) headset.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hmd/gaze_lut/display_correction.hpp"
#include "hmd/optics/chain.hpp"
#include "hmd/sim/scene.hpp"

namespace hmd::calib {

struct DistortionOptions {
  int columns = 65, rows = 65;                               ///< mesh vertices across, down
  std::array<double, 3> wavelengths_nm{610.0, 540.0, 465.0};  ///< the panel's red, green, blue
  int gaze_samples = 0;           ///< 0, or k × k eye rotations (k ≥ 2) over ±gaze_range_deg
  double gaze_range_deg = 30.0;   ///< of the optical axis's yaw and pitch
  std::string validate() const;   ///< empty, or what is wrong
};

/// One eye pose's chief rays at one wavelength.
class ChiefRayTracer {
 public:
  /// Throws InputError when a medium has no data at the wavelength.
  ChiefRayTracer(const sim::Scene& posed, double wavelength_nm);
  struct Ray {
    Eigen::Vector2d tangent;  ///< of the direction between eye and lens: (x / −z, y / −z), HMD frame
    Eigen::Vector2d aim;      ///< the same tangents of the ray leaving the pupil centre (the unknown)
    bool visible = false;     ///< it passes every aperture (cornea, lens rims, mirror, panel)
  };
  /// The chief ray reaching `display_mm` (panel frame: mm from its centre, x right, y up), found by
  /// Newton's method from `aim_guess` to 1e-9 mm; nullopt when it does not converge.
  std::optional<Ray> solve(const Eigen::Vector2d& display_mm, const Eigen::Vector2d& aim_guess) const;
  /// A first aim at a display point: the straight line from the pupil centre.
  Eigen::Vector2d straight_aim(const Eigen::Vector2d& display_mm) const;
  struct Landing {
    Eigen::Vector2d display_mm;  ///< where it meets the panel's plane (panel frame)
    Eigen::Vector2d tangent;     ///< its view tangent, as Ray's
  };
  /// The ray leaving the pupil centre at `aim` through the optics without their rims (the panel's
  /// plane unbounded); nullopt when it misses a surface or is totally reflected.
  std::optional<Landing> forward(const Eigen::Vector2d& aim) const;

 private:
  std::optional<Eigen::Vector2d> land(const Eigen::Vector2d& aim) const;  ///< panel point, unvignetted
  optics::Chain unbounded_, bounded_;
  Eigen::Vector3d pupil_in_hmd_;
  optics::Pose display_from_hmd_;
};

/// The chief rays of a grid of display points (display coordinates, (0, 0) top-left, (1, 1)
/// bottom-right), for the three colours: [channel][row × columns + column]; nullopt where unsolved.
using RayGrid = std::array<std::vector<std::optional<ChiefRayTracer::Ray>>, 3>;
RayGrid trace_grid(const sim::Scene& posed, const std::array<double, 3>& wavelengths_nm,
                   const std::vector<double>& xs, const std::vector<double>& ys);
/// A display coordinate → the panel frame (mm from its centre, y up).
Eigen::Vector2d display_mm(const sim::Display& display, const Eigen::Vector2d& coordinate);

struct DistortionBuildReport {
  int meshes = 0;            ///< static + gaze
  int vertices = 0;          ///< a mesh's
  int visible = 0;           ///< of the static mesh's vertices
  int unsolved = 0;          ///< vertex × colour × mesh with no chief ray (continued from the solved ones)
  int forward_nodes = 0;     ///< the gaze meshes' forward maps: nodes a side (0: none)
  double seconds = 0.0;
};

/// The correction of `scene`'s eye (straight ahead, and over the gaze grid when asked); Throws
/// InputError when no vertex is visible or the options are bad.
gaze_lut::DisplayCorrection build_display_correction(const sim::Scene& scene, std::uint64_t headset_hash,
                                                     const DistortionOptions& options,
                                                     DistortionBuildReport* report = nullptr);

struct DistortionEvalOptions {
  int columns = 40, rows = 50;  ///< held-out display points (cell centres of this grid)
  int gazes = 16;               ///< held-out eye rotations (Halton points over ±gaze_range_deg)
  double gaze_range_deg = 30.0;
  std::string validate() const;
};

/// Quantiles of one residual.
struct Spread {
  double median = 0.0, p95 = 0.0, max = 0.0;
  int count = 0;
};
/// One form's residual at the visible held-out points: per colour in arcmin and display px, and the
/// lateral colour left (display px between red or blue and green).
struct FormResidual {
  std::array<Spread, 3> arcmin, px;
  Spread lateral_colour_px;
};
struct DistortionEvaluation {
  /// Eye straight ahead, every visible held-out point: the mesh as the GPU reads it (linear), the
  /// mesh read cubically (gaze_lut::MeshInterpolation::kCubic), the Panotools form.
  FormResidual mesh, mesh_cubic, panotools;
  /// The same over the regular field: the points where the view stretches at most twice as fast
  /// per mm of panel as at its least (the centre); outside it the view folds at the lens's edge.
  FormResidual mesh_regular, mesh_cubic_regular, panotools_regular, gaze_blend_regular, gaze_blend_cubic_regular,
      gaze_static_regular;
  /// Without per-colour UVs (green's for all): the lateral colour the lens itself makes.
  Spread uncorrected_lateral_colour_px;
  /// Over the held-out gazes (empty count without gaze meshes): the gaze meshes blended, read
  /// linearly and cubically, and the static mesh (pupil swim).
  FormResidual gaze_blend, gaze_blend_cubic, gaze_static;
  int gazes = 0;
  /// The mesh's worst-colour error (arcmin) at each held-out point, row-major (NaN where hidden),
  /// read linearly and cubically; the gaze maps: the blend's worst over the gazes.
  std::vector<double> mesh_map_arcmin, mesh_cubic_map_arcmin, gaze_map_arcmin, gaze_cubic_map_arcmin;
  int map_columns = 0, map_rows = 0;
};
/// `correction` against the exact trace of `truth` (the headset it is used on).
DistortionEvaluation evaluate_display_correction(const sim::Scene& truth,
                                                 const gaze_lut::DisplayCorrection& correction,
                                                 const DistortionEvalOptions& options);

/// A residual map as 8-bit RGB, `scale` px a cell: green 0 → red at `full_scale`, grey where hidden.
std::vector<std::uint8_t> draw_residual_map(const std::vector<double>& values, int columns, int rows,
                                            double full_scale, int scale);

}  // namespace hmd::calib
