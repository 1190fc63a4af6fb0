// Step 3 of the headset calibration (paper §4.1, "Lens Geometry"): a rotationally symmetric lens from a
// point cloud of both its surfaces (mm, HMD frame, as registered to the case's CAD model). The paper's
// reconstruction (PCA frame, two 2nd-order profile polynomials) and, refined from it, a best-fit
// even-asphere description with the lens pose, written as a sequential system.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "hmd/optics/system.hpp"
#include "hmd/sim/scene.hpp"

namespace hmd::calib {

using optics::Vec3;

struct LensProfileOptions {
  int asphere_terms = 2;        ///< even terms A4, A6, … beyond the conic on each surface (0–7)
  bool conic = true;            ///< fit each surface's conic constant (else k = 0)
  double outlier_um = 50.0;     ///< points farther from their surface than this, or than 4× the first
                                ///< fit's RMS if that is more, are left out before the final fit
  std::string medium = "pmma";  ///< the lens material written to the system (its IOR is step 4's)
  std::string validate() const;
};

/// One surface's fit. z is along the lens axis (towards the display), r from it, mm.
struct ProfileSurface {
  std::array<double, 3> polynomial{};  ///< the paper's profile z = p0 + p1 r + p2 r² (PCA frame)
  double polynomial_rms_um = 0.0;
  double vertex_z = 0.0;             ///< refined frame
  double radius = 0.0, conic = 0.0;  ///< vertex radius (mm; > 0: centre towards the display), k
  std::vector<double> coefficients;  ///< A4, A6, … (mm^(1−n))
  double rms_um = 0.0;               ///< orthogonal residual RMS of the refined surface
  double clear_radius = 0.0;         ///< the largest r of its points, rounded down to 0.1 mm
  int points = 0;
};

struct LensProfileFit {
  Vec3 centroid_in_hmd = Vec3::Zero();  ///< μ of the cloud
  Vec3 pca_axis_in_hmd = Vec3::Zero();  ///< e3, pointing from the eye side to the display side
  ProfileSurface eye_side, display_side;
  optics::Pose hmd_from_lens;  ///< refined; the eye-side vertex at the origin, +z the axis
  optics::System system;       ///< eye side first, as scenes/lenses/*.json
  int outliers = 0;
  double seconds = 0.0;
};

/// Fits the lens. Throws InputError when the cloud cannot be a disc-like lens (fewer than 200 points,
/// no two surfaces along the thinnest direction, a surface too sparse for its terms).
LensProfileFit fit_lens_profile(const std::vector<Vec3>& points_in_hmd,
                                const LensProfileOptions& options = {});

/// RMS orthogonal distance (µm, to first order in the slope difference) between each fitted surface
/// and the true lens's, over the true surface's clear aperture: {eye side, display side}.
std::array<double, 2> surface_rms_error_um(const LensProfileFit& fit, const sim::Lens& truth);

/// The fitted lens as an hmdsim.system/1 document (docs/system-format.md).
std::string lens_system_json(const LensProfileFit& fit, const std::string& name);

}  // namespace hmd::calib
