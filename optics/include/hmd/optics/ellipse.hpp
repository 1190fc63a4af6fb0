// Ellipses in the image plane: the direct least-squares fit (Fitzgibbon, Pilu & Fisher 1999, in the
// numerically stable form of Halíř & Flusser 1998) and conversions. Units are those of the points
// (pixels for image labels); angles in radians.
#pragma once

#include <optional>
#include <vector>

#include "hmd/optics/frames.hpp"

namespace hmd::optics {

struct Ellipse {
  Vec2 center = Vec2::Zero();
  double semi_major = 0.0;
  double semi_minor = 0.0;
  /// Angle of the major axis from +x towards +y, in (−π/2, π/2]. In image coordinates (+y down) a
  /// positive angle turns clockwise on screen.
  double angle = 0.0;

  Vec2 point_at(double parameter) const;  ///< the point at eccentric anomaly `parameter` (rad)
};

/// Fits an ellipse to ≥ 5 points; nullopt when the points do not determine one (collinear, fewer than
/// 5, or best fitted by a parabola/hyperbola).
std::optional<Ellipse> fit_ellipse(const std::vector<Vec2>& points);

}  // namespace hmd::optics
