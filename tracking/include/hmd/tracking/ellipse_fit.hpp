// Ellipse fitting for image features: the direct least-squares fit (optics::fit_ellipse, Fitzgibbon /
// Halíř–Flusser) with its failures named, a RANSAC variant, and point-to-ellipse distances. Pixels.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hmd/optics/ellipse.hpp"

namespace hmd::tracking {

using optics::Ellipse;
using optics::Vec2;

struct EllipseFit {
  std::optional<Ellipse> ellipse;
  std::string problem;  ///< why there is no ellipse ("fewer than 5 points", …); empty on success
  int inliers = 0;      ///< points within the inlier distance (all points for the direct fit)
  double rms_px = 0.0;  ///< RMS distance of the inliers to the ellipse
};

/// The direct fit to every point. Degenerate input (fewer than 5 points, collinear points, a conic
/// that is not an ellipse) is reported in `problem`, never fitted.
EllipseFit fit_ellipse_direct(const std::vector<Vec2>& points);

struct RansacOptions {
  int iterations = 200;              ///< at most; fewer once a sample is all inliers with 99.9 % probability
  double inlier_px = 1.0;            ///< distance below which a point supports a candidate
  double min_inlier_fraction = 0.5;  ///< below this the fit is reported as failed
  std::uint64_t seed = 1;            ///< deterministic sampling
  /// Candidates outside these bounds are never chosen (a pupil seen at ≤ 60° is not a sliver).
  double min_axis_ratio = 0.0;
  double min_semi_major_px = 0.0;
  double max_semi_major_px = std::numeric_limits<double>::infinity();
};
/// RANSAC on 5-point samples, then the direct fit to the best candidate's inliers.
EllipseFit fit_ellipse_ransac(const std::vector<Vec2>& points, const RansacOptions& options = {});

/// The ellipse's shape: M = a b R diag(a⁻², b⁻²) Rᵀ, of unit determinant, with (p − c)ᵀ M (p − c) = a b
/// on the ellipse.
Eigen::Matrix2d shape_matrix(const Ellipse& e);

/// RANSAC for an ellipse of known shape and unknown centre and size: (p − c)ᵀ M (p − c) = r², with
/// `shape` M symmetric positive definite of unit determinant. In the coordinates M^½ p the ellipse is
/// a circle, so samples are 3 points; the winner's inliers get the geometric circle fit there. The
/// size bounds and the inlier distance apply as in fit_ellipse_ransac (min_axis_ratio does not).
EllipseFit fit_shaped_ellipse_ransac(const std::vector<Vec2>& points, const Eigen::Matrix2d& shape,
                                     const RansacOptions& options = {});

/// Least squares for an ellipse whose shape is known to within `shape_sigma`: the points' radial
/// distances (√((p − c)ᵀ M (p − c)) − r, M of unit determinant: px for circles) over `point_sigma_px`,
/// and the two free entries of M ((M₁₁ − M₂₂)/2, M₁₂) against `shape`'s over `shape_sigma`. A long
/// arc fixes the shape by itself; a short one leaves it to the prior. Starts from `start`
/// (Levenberg–Marquardt); needs ≥ 3 points.
EllipseFit fit_ellipse_near_shape(const std::vector<Vec2>& points, const Ellipse& start,
                                  const Eigen::Matrix2d& shape, double shape_sigma, double point_sigma_px);

/// The distance of `p` from the ellipse's curve, to first order (the implicit function over its
/// gradient, Sampson); exact on the curve and for circles, within 1 % for p within 20 % of the size.
double ellipse_distance(const Ellipse& e, const Vec2& p);

/// The points within `limit_px` of the ellipse (by ellipse_distance).
std::vector<Vec2> points_near(const Ellipse& e, const std::vector<Vec2>& points, double limit_px);

}  // namespace hmd::tracking
