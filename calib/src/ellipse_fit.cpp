#include "hmd/calib/ellipse_fit.hpp"

#include <algorithm>
#include <cmath>

#include "hmd/sim/random.hpp"

namespace hmd::calib {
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

}  // namespace

double ellipse_distance(const Ellipse& e, const Vec2& p) {
  return DistanceTo(e)(p);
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
  EllipseFit best;
  if (points.size() < 5) {
    best.problem = "fewer than 5 points (" + std::to_string(points.size()) + ")";
    return best;
  }
  sim::Rng rng(options.seed, points.size());
  std::vector<Vec2> sample(5);
  // Adaptive stop: after enough samples that one of them was all inliers with 99.9 % probability,
  // at the best inlier ratio so far.
  int needed = options.iterations;
  for (int it = 0; it < std::min(needed, options.iterations); ++it) {
    for (int k = 0; k < 5; ++k) sample[k] = points[rng.next() % points.size()];
    const std::optional<Ellipse> candidate = optics::fit_ellipse(sample);
    if (!candidate || candidate->semi_minor < options.min_axis_ratio * candidate->semi_major ||
        candidate->semi_major > options.max_semi_major_px)
      continue;
    const auto [n, rms] = support(*candidate, points, options.inlier_px);
    if (n > best.inliers || (n == best.inliers && rms < best.rms_px)) {
      best.ellipse = candidate;
      best.inliers = n;
      best.rms_px = rms;
      const double w = static_cast<double>(n) / static_cast<double>(points.size());
      const double all_inliers = std::pow(w, 5);
      if (all_inliers >= 1.0 - 1e-12) break;
      needed = static_cast<int>(std::ceil(std::log(1e-3) / std::log(1.0 - all_inliers)));
    }
  }
  if (!best.ellipse || best.inliers < options.min_inlier_fraction * static_cast<double>(points.size())) {
    EllipseFit failed;
    failed.problem = "no ellipse is supported by " +
                     std::to_string(static_cast<int>(100.0 * options.min_inlier_fraction)) +
                     " % of the points within " + std::to_string(options.inlier_px) + " px";
    return failed;
  }
  std::vector<Vec2> inliers;
  const DistanceTo distance(*best.ellipse);
  for (const Vec2& p : points)
    if (distance(p) <= options.inlier_px) inliers.push_back(p);
  EllipseFit refit = fit_ellipse_direct(inliers);
  if (!refit.ellipse) return best;
  refit.inliers = support(*refit.ellipse, points, options.inlier_px).first;
  return refit;
}

}  // namespace hmd::calib
