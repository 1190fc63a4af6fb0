// The apparent pupil's shape across the eye-camera image, traced through the headset model: the
// prior with which the tracker fits a pupil that a lid leaves only a short arc of (docs/tracking.md,
// "Shape prior"). Pixels; the pupil's radius in mm.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "hmd/tracking/ellipse_fit.hpp"

namespace hmd::tracking {

/// The pupil ellipse with its centre at some image point: (p − c)ᵀ M (p − c) = r², M symmetric with
/// unit determinant (the shape), r = √(a b) in px per mm of the pupil's radius (the size).
struct PupilShape {
  Eigen::Matrix2d metric = Eigen::Matrix2d::Identity();
  double px_per_mm = 0.0;
};
/// The shape and size of `e` over a pupil of radius `radius_mm`.
PupilShape shape_of(const Ellipse& e, double radius_mm);

struct PupilShapeSample {
  Vec2 center_px = Vec2::Zero();  ///< centre of the traced pupil's apparent ellipse
  double radius_mm = 0.0;         ///< the pupil's
  PupilShape shape;
};

/// Polynomials in the image position (of `degree`) times a quadratic in the pupil's radius, for the
/// shape's two free entries ((M₁₁ − M₂₂)/2, M₁₂) and log px_per_mm: least squares over traced samples.
class PupilShapePrior {
 public:
  /// Throws InputError when there are fewer than twice as many samples as the polynomials' terms.
  PupilShapePrior(const std::vector<PupilShapeSample>& samples, int degree);
  /// The shape of a pupil of `radius_mm` centred at `center_px`. The polynomials are not
  /// extrapolated: a centre outside the samples' convex hull is replaced by the nearest sample's,
  /// and the radius is clamped to the samples' range.
  PupilShape at(const Vec2& center_px, double radius_mm) const;

 private:
  Eigen::VectorXd basis(const Vec2& p, double radius_mm) const;
  int degree_;
  Vec2 origin_;
  std::vector<Vec2> centers_;
  std::vector<cv::Point2f> hull_;
  double scale_ = 1.0, radius_low_ = 0.0, radius_high_ = 0.0;
  Eigen::Matrix<double, Eigen::Dynamic, 3> coefficients_;
};

}  // namespace hmd::tracking
