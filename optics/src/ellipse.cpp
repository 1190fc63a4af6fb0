#include "hmd/optics/ellipse.hpp"

#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>

namespace hmd::optics {

Vec2 Ellipse::point_at(double parameter) const {
  const double c = std::cos(angle), s = std::sin(angle);
  const double u = semi_major * std::cos(parameter), v = semi_minor * std::sin(parameter);
  return center + Vec2(c * u - s * v, s * u + c * v);
}

std::optional<Ellipse> fit_ellipse(const std::vector<Vec2>& points) {
  if (points.size() < 5) return std::nullopt;
  // Centre and scale the data so the scatter matrices are well conditioned.
  Vec2 mean = Vec2::Zero();
  for (const Vec2& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  double scale = 0.0;
  for (const Vec2& p : points) scale += (p - mean).norm();
  scale /= static_cast<double>(points.size());
  if (!(scale > 0.0)) return std::nullopt;

  // Conic a x² + b xy + c y² + d x + e y + f = 0; quadratic part a1 = (a, b, c), linear a2 = (d, e, f).
  Eigen::Matrix3d s1 = Eigen::Matrix3d::Zero(), s2 = Eigen::Matrix3d::Zero(), s3 = Eigen::Matrix3d::Zero();
  for (const Vec2& p : points) {
    const Vec2 q = (p - mean) / scale;
    const Eigen::Vector3d quad(q.x() * q.x(), q.x() * q.y(), q.y() * q.y());
    const Eigen::Vector3d lin(q.x(), q.y(), 1.0);
    s1 += quad * quad.transpose();
    s2 += quad * lin.transpose();
    s3 += lin * lin.transpose();
  }
  const Eigen::FullPivLU<Eigen::Matrix3d> s3_lu(s3);
  if (!s3_lu.isInvertible()) return std::nullopt;  // collinear points
  const Eigen::Matrix3d t = -s3_lu.solve(s2.transpose());
  const Eigen::Matrix3d m = s1 + s2 * t;
  // Premultiply by the inverse of the constraint matrix C1 = [[0,0,2],[0,-1,0],[2,0,0]].
  Eigen::Matrix3d reduced;
  reduced.row(0) = m.row(2) / 2.0;
  reduced.row(1) = -m.row(1);
  reduced.row(2) = m.row(0) / 2.0;
  const Eigen::EigenSolver<Eigen::Matrix3d> eig(reduced);
  int best = -1;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d v = eig.eigenvectors().col(i).real();
    if (std::abs(eig.eigenvalues()(i).imag()) > 1e-9 * (1.0 + std::abs(eig.eigenvalues()(i).real())))
      continue;
    if (4.0 * v(0) * v(2) - v(1) * v(1) > 0.0) best = i;  // the ellipse-specific constraint
  }
  if (best < 0) return std::nullopt;
  const Eigen::Vector3d a1 = eig.eigenvectors().col(best).real();
  const Eigen::Vector3d a2 = t * a1;
  const double a = a1(0), b = a1(1), c = a1(2), d = a2(0), e = a2(1), f = a2(2);

  // Centre: the gradient of the conic vanishes.
  const double det = 4.0 * a * c - b * b;
  const Vec2 q0((b * e - 2.0 * c * d) / det, (b * d - 2.0 * a * e) / det);
  const double f0 =
      a * q0.x() * q0.x() + b * q0.x() * q0.y() + c * q0.y() * q0.y() + d * q0.x() + e * q0.y() + f;
  Eigen::Matrix2d quadratic;
  quadratic << a, b / 2.0, b / 2.0, c;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> axes(quadratic);
  const double l0 = axes.eigenvalues()(0), l1 = axes.eigenvalues()(1);  // ascending
  if (!(-f0 / l0 > 0.0) || !(-f0 / l1 > 0.0)) return std::nullopt;
  Ellipse out;
  out.center = mean + scale * q0;
  // The smaller eigenvalue belongs to the longer axis; the sign of (a, b, c) cancels in −f0/λ.
  const bool first_is_major = std::abs(l0) < std::abs(l1);
  out.semi_major = scale * std::sqrt(-f0 / (first_is_major ? l0 : l1));
  out.semi_minor = scale * std::sqrt(-f0 / (first_is_major ? l1 : l0));
  const Vec2 major = axes.eigenvectors().col(first_is_major ? 0 : 1);
  out.angle = std::atan2(major.y(), major.x());
  if (out.angle <= -std::numbers::pi / 2) out.angle += std::numbers::pi;
  if (out.angle > std::numbers::pi / 2) out.angle -= std::numbers::pi;
  if (!out.center.allFinite() || !std::isfinite(out.semi_major) || !std::isfinite(out.semi_minor))
    return std::nullopt;
  return out;
}

}  // namespace hmd::optics
