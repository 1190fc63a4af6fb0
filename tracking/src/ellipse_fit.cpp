#include "hmd/tracking/ellipse_fit.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <tuple>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "hmd/core/random.hpp"

namespace hmd::tracking {
namespace {

/// ellipse_distance with the ellipse's rotation worked out once, for loops over many points.
class DistanceTo {
 public:
  explicit DistanceTo(const Ellipse& e) : e_(e), c_(std::cos(e.angle)), s_(std::sin(e.angle)) {}
  double operator()(const Vec2& p) const {
    const Vec2 d = p - e_.center;
    const double u = (c_ * d.x() + s_ * d.y()) / e_.semi_major,
                 v = (-s_ * d.x() + c_ * d.y()) / e_.semi_minor;
    const double f = u * u + v * v - 1.0;
    // Gradient of f with respect to the point: 2 (u / a, v / b) in the ellipse frame.
    const double gu = u / e_.semi_major, gv = v / e_.semi_minor;
    const double g = 2.0 * std::sqrt(gu * gu + gv * gv);
    if (g == 0.0) return std::min(e_.semi_major, e_.semi_minor);  // the centre
    // Sampson's first-order distance f/|∇f|, made exact along the radial direction for circles by
    // using the normalised radius: (√(f + 1) − 1) · |∇f|⁻¹ · 2√(f + 1).
    const double r = std::sqrt(f + 1.0);
    return std::abs((r - 1.0) * 2.0 * r / g);
  }

 private:
  const Ellipse& e_;
  double c_, s_;
};

/// The RMS distance of the points within `limit` (all when infinite), and how many there are.
std::pair<int, double> support(const Ellipse& e, const std::vector<Vec2>& points, double limit) {
  const DistanceTo distance(e);
  int n = 0;
  double sum = 0.0;
  for (const Vec2& p : points) {
    const double d = distance(p);
    if (d <= limit) {
      ++n;
      sum += d * d;
    }
  }
  return {n, n > 0 ? std::sqrt(sum / n) : 0.0};
}

/// The RANSAC loop of both fits: `candidate` gives the ellipse through `sample_size` points (or
/// nullopt); candidates outside the size bounds are skipped; the one with the most inliers (then
/// the lowest RMS) wins. Adaptive stop: after enough samples that one of them was all inliers with
/// 99.9 % probability at the best inlier ratio so far.
template <class Candidate>
EllipseFit ransac(const std::vector<Vec2>& points, int sample_size, const RansacOptions& options,
                  const Candidate& candidate) {
  EllipseFit best;
  if (points.size() < static_cast<size_t>(sample_size)) {
    best.problem =
        "fewer than " + std::to_string(sample_size) + " points (" + std::to_string(points.size()) + ")";
    return best;
  }
  core::Rng rng(options.seed, points.size());
  std::vector<Vec2> sample(static_cast<size_t>(sample_size));
  int needed = options.iterations;
  for (int it = 0; it < std::min(needed, options.iterations); ++it) {
    for (Vec2& s : sample) s = points[rng.next() % points.size()];
    const std::optional<Ellipse> e = candidate(sample);
    if (!e || e->semi_major > options.max_semi_major_px || e->semi_major < options.min_semi_major_px)
      continue;
    const auto [n, rms] = support(*e, points, options.inlier_px);
    if (n > best.inliers || (n == best.inliers && rms < best.rms_px)) {
      best.ellipse = e;
      best.inliers = n;
      best.rms_px = rms;
      const double all_inliers =
          std::pow(static_cast<double>(n) / static_cast<double>(points.size()), sample_size);
      if (all_inliers >= 1.0 - 1e-12) break;
      // In double first: a poor first candidate asks for more samples than an int holds.
      needed = static_cast<int>(
          std::min<double>(std::ceil(std::log(1e-3) / std::log(1.0 - all_inliers)), options.iterations));
    }
  }
  if (!best.ellipse || best.inliers < options.min_inlier_fraction * static_cast<double>(points.size())) {
    EllipseFit failed;
    failed.problem = "no ellipse is supported by " +
                     std::to_string(static_cast<int>(100.0 * options.min_inlier_fraction)) +
                     " % of the points within " + std::to_string(options.inlier_px) + " px";
    return failed;
  }
  return best;
}

struct Circle {
  Vec2 center;
  double radius;
};

/// The circle through three points; nullopt when they are (nearly) collinear.
std::optional<Circle> circle_through(const Vec2& a, const Vec2& b, const Vec2& c) {
  const Vec2 u = b - a, v = c - a;
  const double d = 2.0 * (u.x() * v.y() - u.y() * v.x());
  if (std::abs(d) < 1e-9 * u.squaredNorm() * v.norm() + 1e-300) return std::nullopt;
  const Vec2 o((v.y() * u.squaredNorm() - u.y() * v.squaredNorm()) / d,
               (-v.x() * u.squaredNorm() + u.x() * v.squaredNorm()) / d);
  return Circle{a + o, o.norm()};
}

/// Minimises Σ (|q − c| − r)² from `start` by Gauss–Newton (a few steps: the start is RANSAC's).
Circle fit_circle_geometric(const std::vector<Vec2>& q, Circle start) {
  for (int it = 0; it < 20; ++it) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (const Vec2& p : q) {
      const Vec2 d = p - start.center;
      const double n = d.norm();
      if (n == 0.0) continue;
      const Eigen::Vector3d j(-d.x() / n, -d.y() / n, -1.0);
      jtj += j * j.transpose();
      jtr += j * (n - start.radius);
    }
    const Eigen::Vector3d step = jtj.ldlt().solve(-jtr);
    if (!step.allFinite()) break;
    start.center += step.head<2>();
    start.radius += step.z();
    if (step.norm() < 1e-9 * start.radius) break;
  }
  return start;
}

/// The coordinates M^½ p in which an ellipse of shape M is a circle, and back.
struct ShapedCoordinates {
  explicit ShapedCoordinates(const Eigen::Matrix2d& shape) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(shape);
    const Eigen::Vector2d l = eig.eigenvalues();  // ascending: the first is the major axis's
    to_circle = eig.eigenvectors() * l.cwiseSqrt().asDiagonal() * eig.eigenvectors().transpose();
    from_circle =
        eig.eigenvectors() * l.cwiseSqrt().cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
    major_scale = std::sqrt(l.x());
    minor_scale = std::sqrt(l.y());
    const Eigen::Vector2d major = eig.eigenvectors().col(0);
    angle = std::atan2(major.y(), major.x());
    if (angle <= -std::numbers::pi / 2) angle += std::numbers::pi;
    if (angle > std::numbers::pi / 2) angle -= std::numbers::pi;
  }
  Ellipse ellipse(const Circle& c) const {
    return Ellipse{from_circle * c.center, c.radius / major_scale, c.radius / minor_scale, angle};
  }
  Eigen::Matrix2d to_circle, from_circle;
  double major_scale = 1.0, minor_scale = 1.0, angle = 0.0;
};

/// The unit-determinant matrix with free entries (p, q) = ((M₁₁ − M₂₂)/2, M₁₂).
template <class T>
Eigen::Matrix<T, 2, 2> unit_metric(const T& p, const T& q) {
  using std::sqrt;
  const T c = sqrt(T(1.0) + p * p + q * q);
  Eigen::Matrix<T, 2, 2> m;
  m << c + p, q, q, c - p;
  return m;
}

/// Levenberg–Marquardt for fit_ellipse_near_shape over e = {centre (x, y), size r, shape (p, q)}:
/// each point's radial distance √(dᵀ M d) − r (d = point − centre, M = unit_metric(p, q)) over
/// `point_sigma`, and the shape's free entries against the prior's (p₀, q₀) over `shape_sigma`.
/// Analytic derivatives (tests compare the fit with exact ellipses); returns false when the
/// iterations do not reach a usable minimum.
class NearShapeProblem {
 public:
  using Vector5 = Eigen::Matrix<double, 5, 1>;
  NearShapeProblem(const std::vector<Vec2>& points, double point_sigma, double p0, double q0, double shape_sigma)
      : points_(points), point_sigma_(point_sigma), p0_(p0), q0_(q0), shape_sigma_(shape_sigma) {}

  /// The sum of squared residuals at `e`, and with `jtj`/`jtr` the normal equations' JᵀJ and Jᵀr.
  double cost(const Vector5& e, Eigen::Matrix<double, 5, 5>* jtj = nullptr, Vector5* jtr = nullptr) const {
    const double p = e[3], q = e[4], c = std::sqrt(1.0 + p * p + q * q);
    const Eigen::Matrix2d m = unit_metric(p, q);
    if (jtj) jtj->setZero();
    if (jtr) jtr->setZero();
    double sum = 0.0;
    for (const Vec2& point : points_) {
      const Vec2 d = point - e.head<2>();
      const double q2 = d.dot(m * d);
      // √ has no derivative at 0: a point at the centre is as far as the size.
      const double s = q2 > 1e-12 ? std::sqrt(q2) : 0.0;
      const double r = (s - e[2]) / point_sigma_;
      sum += r * r;
      if (!jtj) continue;
      Vector5 j = Vector5::Zero();
      if (s > 0.0) {
        const Vec2 md = m * d;
        const double dx2 = d.x() * d.x(), dy2 = d.y() * d.y();
        Vector5 dq2;
        dq2 << -2.0 * md.x(), -2.0 * md.y(), 0.0, (p / c + 1.0) * dx2 + (p / c - 1.0) * dy2,
            q / c * (dx2 + dy2) + 2.0 * d.x() * d.y();
        j = dq2 / (2.0 * s);
      }
      j[2] = -1.0;
      j /= point_sigma_;
      *jtj += j * j.transpose();
      *jtr += j * r;
    }
    const double rp = (p - p0_) / shape_sigma_, rq = (q - q0_) / shape_sigma_;
    sum += rp * rp + rq * rq;
    if (jtj) {
      const double w = 1.0 / (shape_sigma_ * shape_sigma_);
      (*jtj)(3, 3) += w;
      (*jtj)(4, 4) += w;
      (*jtr)[3] += rp / shape_sigma_;
      (*jtr)[4] += rq / shape_sigma_;
    }
    return sum;
  }

  /// Up to `iterations` damped Gauss–Newton steps from `e` (in place); stops when a step moves no
  /// parameter by more than 1e-10 of its size.
  bool minimise(Vector5& e, int iterations) const {
    double lambda = 1e-4, current = cost(e);
    for (int k = 0; k < iterations; ++k) {
      Eigen::Matrix<double, 5, 5> jtj;
      Vector5 jtr;
      cost(e, &jtj, &jtr);
      bool improved = false;
      for (int tries = 0; tries < 20 && !improved; ++tries) {
        Eigen::Matrix<double, 5, 5> a = jtj;
        a.diagonal() += lambda * jtj.diagonal().cwiseMax(1e-12);
        const Vector5 step = a.ldlt().solve(-jtr);
        if (!step.allFinite()) return false;
        const double next = cost(e + step);
        if (next <= current) {
          e += step;
          const bool converged = step.cwiseAbs().maxCoeff() <= 1e-10 * (1.0 + e.cwiseAbs().maxCoeff());
          current = next;
          lambda = std::max(lambda / 10.0, 1e-12);
          improved = true;
          if (converged) return std::isfinite(current);
        } else {
          lambda *= 10.0;
        }
      }
      if (!improved) break;  // no step lowers the cost: a minimum to rounding
    }
    return std::isfinite(current) && e.allFinite();
  }

 private:
  const std::vector<Vec2>& points_;
  double point_sigma_, p0_, q0_, shape_sigma_;
};

}  // namespace

Eigen::Matrix2d shape_matrix(const Ellipse& e) {
  const double a = e.semi_major, b = e.semi_minor, c = std::cos(e.angle), s = std::sin(e.angle);
  Eigen::Matrix2d r;
  r << c, -s, s, c;
  return a * b * r * Eigen::Vector2d(1.0 / (a * a), 1.0 / (b * b)).asDiagonal() * r.transpose();
}

double ellipse_distance(const Ellipse& e, const Vec2& p) {
  return DistanceTo(e)(p);
}

std::vector<Vec2> points_near(const Ellipse& e, const std::vector<Vec2>& points, double limit_px) {
  std::vector<Vec2> in;
  const DistanceTo distance(e);
  for (const Vec2& p : points)
    if (distance(p) <= limit_px) in.push_back(p);
  return in;
}

EllipseFit fit_ellipse_direct(const std::vector<Vec2>& points) {
  EllipseFit fit;
  if (points.size() < 5) {
    fit.problem = "fewer than 5 points (" + std::to_string(points.size()) + ")";
    return fit;
  }
  fit.ellipse = optics::fit_ellipse(points);
  if (!fit.ellipse) {
    fit.problem = "degenerate points: collinear, or best fitted by a parabola or hyperbola";
    return fit;
  }
  const auto [n, rms] = support(*fit.ellipse, points, std::numeric_limits<double>::infinity());
  fit.inliers = n;
  fit.rms_px = rms;
  return fit;
}

EllipseFit fit_ellipse_ransac(const std::vector<Vec2>& points, const RansacOptions& options) {
  const EllipseFit best = ransac(points, 5, options, [&](const std::vector<Vec2>& sample) {
    std::optional<Ellipse> e = optics::fit_ellipse(sample);
    if (e && e->semi_minor < options.min_axis_ratio * e->semi_major) e.reset();
    return e;
  });
  if (!best.ellipse) return best;
  EllipseFit refit = fit_ellipse_direct(points_near(*best.ellipse, points, options.inlier_px));
  if (!refit.ellipse) return best;
  refit.inliers = support(*refit.ellipse, points, options.inlier_px).first;
  return refit;
}

EllipseFit fit_shaped_ellipse_ransac(const std::vector<Vec2>& points, const Eigen::Matrix2d& shape,
                                     const RansacOptions& options) {
  if (!(shape.allFinite() && shape(0, 0) > 0.0 && shape.determinant() > 0.0)) {
    EllipseFit failed;
    failed.problem = "the shape matrix is not positive definite";
    return failed;
  }
  const ShapedCoordinates coords(shape);
  std::vector<Vec2> q(points.size());
  for (size_t i = 0; i < points.size(); ++i) q[i] = coords.to_circle * points[i];
  // The samples are drawn from the points; their circle is found in the circle coordinates.
  const EllipseFit best = ransac(points, 3, options, [&](const std::vector<Vec2>& sample) {
    const std::optional<Circle> c = circle_through(coords.to_circle * sample[0], coords.to_circle * sample[1],
                                                   coords.to_circle * sample[2]);
    return c ? std::optional<Ellipse>(coords.ellipse(*c)) : std::nullopt;
  });
  if (!best.ellipse) return best;
  // The geometric circle fit (Gauss–Newton on the radial residuals) to the inliers, twice: the
  // second time to the inliers of the first fit.
  Circle circle{coords.to_circle * best.ellipse->center, best.ellipse->semi_major * coords.major_scale};
  for (int round = 0; round < 2; ++round) {
    std::vector<Vec2> in;
    const DistanceTo distance(coords.ellipse(circle));
    for (size_t i = 0; i < points.size(); ++i)
      if (distance(points[i]) <= options.inlier_px) in.push_back(q[i]);
    if (in.size() < 3) break;
    circle = fit_circle_geometric(in, circle);
  }
  EllipseFit fit;
  fit.ellipse = coords.ellipse(circle);
  std::tie(fit.inliers, fit.rms_px) = support(*fit.ellipse, points, options.inlier_px);
  // The refit answers to the same bounds as the candidates; otherwise RANSAC's winner stands.
  if (!(fit.ellipse->semi_major >= options.min_semi_major_px &&
        fit.ellipse->semi_major <= options.max_semi_major_px) ||
      fit.inliers < options.min_inlier_fraction * static_cast<double>(points.size()))
    return best;
  return fit;
}

EllipseFit fit_ellipse_near_shape(const std::vector<Vec2>& points, const Ellipse& start,
                                  const Eigen::Matrix2d& shape, double shape_sigma, double point_sigma_px) {
  EllipseFit fit;
  if (points.size() < 3) {
    fit.problem = "fewer than 3 points (" + std::to_string(points.size()) + ")";
    return fit;
  }
  const Eigen::Matrix2d start_metric = shape_matrix(start);
  NearShapeProblem::Vector5 e;
  e << start.center.x(), start.center.y(), std::sqrt(start.semi_major * start.semi_minor),
      0.5 * (start_metric(0, 0) - start_metric(1, 1)), start_metric(0, 1);
  const NearShapeProblem problem(points, point_sigma_px, 0.5 * (shape(0, 0) - shape(1, 1)), shape(0, 1), shape_sigma);
  if (!problem.minimise(e, 30) || !(e[2] > 0.0)) {
    fit.problem = "the fit near the prior's shape did not converge";
    return fit;
  }
  const ShapedCoordinates coords(unit_metric(e[3], e[4]));
  fit.ellipse = coords.ellipse(Circle{coords.to_circle * Vec2(e[0], e[1]), e[2]});
  std::tie(fit.inliers, fit.rms_px) = support(*fit.ellipse, points, std::numeric_limits<double>::infinity());
  return fit;
}

}  // namespace hmd::tracking
