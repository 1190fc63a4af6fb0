#include "hmd/tracking/pupil_shape.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/QR>
#include <opencv2/imgproc.hpp>

#include "hmd/core/error.hpp"

namespace hmd::tracking {

PupilShape shape_of(const Ellipse& e, double radius_mm) {
  return PupilShape{shape_matrix(e), std::sqrt(e.semi_major * e.semi_minor) / radius_mm};
}

PupilShapePrior::PupilShapePrior(const std::vector<PupilShapeSample>& samples, int degree) : degree_(degree) {
  const int terms = 3 * (degree + 1) * (degree + 2) / 2;
  if (static_cast<int>(samples.size()) < 2 * terms)
    throw InputError("pupil shape prior: " + std::to_string(samples.size()) + " traced pupils for " +
                     std::to_string(terms) + " polynomial terms (at least twice as many are needed)");
  Vec2 low = samples.front().center_px, high = low;
  radius_low_ = radius_high_ = samples.front().radius_mm;
  for (const PupilShapeSample& s : samples) {
    low = low.cwiseMin(s.center_px);
    high = high.cwiseMax(s.center_px);
    radius_low_ = std::min(radius_low_, s.radius_mm);
    radius_high_ = std::max(radius_high_, s.radius_mm);
  }
  for (const PupilShapeSample& s : samples) centers_.push_back(s.center_px);
  std::vector<cv::Point2f> points;
  for (const Vec2& c : centers_) points.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
  cv::convexHull(points, hull_);
  origin_ = 0.5 * (low + high);
  scale_ = std::max(0.5 * (high - low).maxCoeff(), 1.0);
  Eigen::MatrixXd a(samples.size(), terms);
  Eigen::Matrix<double, Eigen::Dynamic, 3> y(samples.size(), 3);
  for (size_t i = 0; i < samples.size(); ++i) {
    const Eigen::Matrix2d& m = samples[i].shape.metric;
    a.row(static_cast<Eigen::Index>(i)) = basis(samples[i].center_px, samples[i].radius_mm).transpose();
    y.row(static_cast<Eigen::Index>(i)) << 0.5 * (m(0, 0) - m(1, 1)), m(0, 1),
        std::log(samples[i].shape.px_per_mm);
  }
  coefficients_ = a.colPivHouseholderQr().solve(y);
}

Eigen::VectorXd PupilShapePrior::basis(const Vec2& p, double radius_mm) const {
  const Vec2 u = (p - origin_) / scale_;
  // The radius mapped to [−1, 1] over the samples' range (0 when they have one radius).
  const double w = radius_high_ > radius_low_
                       ? (2.0 * radius_mm - radius_low_ - radius_high_) / (radius_high_ - radius_low_)
                       : 0.0;
  Eigen::VectorXd b(3 * (degree_ + 1) * (degree_ + 2) / 2);
  int k = 0;
  for (int total = 0; total <= degree_; ++total)
    for (int j = 0; j <= total; ++j) {
      const double m = std::pow(u.x(), total - j) * std::pow(u.y(), j);
      b(k++) = m;
      b(k++) = m * w;
      b(k++) = m * w * w;
    }
  return b;
}

PupilShape PupilShapePrior::at(const Vec2& center_px, double radius_mm) const {
  // Beyond the traced centres' hull the polynomials would extrapolate: the nearest traced centre
  // stands in.
  Vec2 p = center_px;
  if (cv::pointPolygonTest(hull_, cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y())), false) <
      0)
    p = *std::min_element(centers_.begin(), centers_.end(), [&](const Vec2& a, const Vec2& b) {
      return (a - center_px).squaredNorm() < (b - center_px).squaredNorm();
    });
  const Eigen::Vector3d v =
      coefficients_.transpose() * basis(p, std::clamp(radius_mm, radius_low_, radius_high_));
  // Unit determinant: (c + p)(c − p) − s² = 1.
  const double c = std::sqrt(1.0 + v.x() * v.x() + v.y() * v.y());
  PupilShape shape;
  shape.metric << c + v.x(), v.y(), v.y(), c - v.x();
  shape.px_per_mm = std::exp(v.z());
  return shape;
}

}  // namespace hmd::tracking
