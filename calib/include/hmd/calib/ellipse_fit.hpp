// Ellipse fitting for image features: the direct least-squares fit (optics::fit_ellipse, Fitzgibbon /
// Halíř–Flusser) with its failures named, a RANSAC variant, and point-to-ellipse distances. Pixels.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "hmd/optics/ellipse.hpp"

namespace hmd::calib {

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
  double max_semi_major_px = std::numeric_limits<double>::infinity();
};
/// RANSAC on 5-point samples, then the direct fit to the best candidate's inliers.
EllipseFit fit_ellipse_ransac(const std::vector<Vec2>& points, const RansacOptions& options = {});

/// The distance of `p` from the ellipse's curve, to first order (the implicit function over its
/// gradient, Sampson); exact on the curve and for circles, within 1 % for p within 20 % of the size.
double ellipse_distance(const Ellipse& e, const Vec2& p);

}  // namespace hmd::calib
