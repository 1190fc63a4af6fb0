// Starburst (Li, Winfield & Parkhurst 2005), after the COGAIN survey §3.1: rays from a start point
// stop at the first strong dark-to-bright step; secondary rays from each such feature return
// towards the start; the start moves to the features' centre until it settles; a RANSAC ellipse
// through the features; then the model-based refinement, which moves the ellipse (Nelder–Mead, OpenCV's downhill simplex)
// to maximise the mean intensity step across its curve. Start point: Alg. 2's p̃ of Stengel et al.
// (the original starts from the image centre or the last frame). Glints are inpainted first.
#include <array>
#include <cmath>
#include <numbers>

#include <opencv2/core/optim.hpp>
#include <opencv2/imgproc.hpp>

#include "hmd/tracking/stengel.hpp"
#include "pupil_methods.hpp"

namespace hmd::tracking::detail {
namespace {

float sample(const cv::Mat& f, const Vec2& p) {
  const int x = static_cast<int>(std::floor(p.x())), y = static_cast<int>(std::floor(p.y()));
  if (x < 0 || y < 0 || x + 1 >= f.cols || y + 1 >= f.rows) return 1.0f;
  const float ax = static_cast<float>(p.x() - x), ay = static_cast<float>(p.y() - y);
  const float* r0 = f.ptr<float>(y);
  const float* r1 = f.ptr<float>(y + 1);
  return (1 - ay) * ((1 - ax) * r0[x] + ax * r0[x + 1]) + ay * ((1 - ax) * r1[x] + ax * r1[x + 1]);
}

/// Marches from `from` along `direction` (unit) in 1 px steps, inside the mask, and returns the
/// first point where the intensity rises by more than `threshold` per pixel.
std::optional<Vec2> march(const cv::Mat& f, const cv::Mat& mask, const Vec2& from, const Vec2& direction,
                          double threshold) {
  const double reach = std::hypot(f.cols, f.rows);
  float previous = sample(f, from);
  for (double t = 1.0; t < reach; t += 1.0) {
    const Vec2 p = from + t * direction;
    const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
    if (x < 0 || y < 0 || x >= f.cols || y >= f.rows || !mask.at<std::uint8_t>(y, x)) return std::nullopt;
    const float v = sample(f, p);
    if (v - previous > threshold) return from + (t - 0.5) * direction;
    previous = v;
  }
  return std::nullopt;
}

Vec2 unit(double angle) {
  return Vec2(std::cos(angle), std::sin(angle));
}

/// The mean step in intensity from just inside to just outside the ellipse (±1 px along the radius).
double edge_step(const cv::Mat& f, const Ellipse& e) {
  double sum = 0.0;
  constexpr int kPoints = 64;
  for (int k = 0; k < kPoints; ++k) {
    const double s = 2.0 * std::numbers::pi * k / kPoints;
    const Vec2 p = e.point_at(s);
    const Vec2 radial = (p - e.center).normalized();
    sum += sample(f, p + radial) - sample(f, p - radial);
  }
  return sum / kPoints;
}

/// −(the edge step) of the ellipse x = (cx, cy, a, b, angle) for OpenCV's downhill simplex, which
/// minimises and knows no bounds: outside the box of `low` … `high` the cost is +1 (the step is at
/// most 1), so the simplex stays inside it.
class Refinement : public cv::MinProblemSolver::Function {
 public:
  Refinement(const cv::Mat& frame, std::array<double, 5> low, std::array<double, 5> high)
      : frame_(frame), low_(low), high_(high) {}
  int getDims() const override { return 5; }
  double calc(const double* x) const override {
    for (int i = 0; i < 5; ++i)
      if (!(x[i] >= low_[i] && x[i] <= high_[i])) return 1.0;
    Ellipse e;
    e.center = Vec2(x[0], x[1]);
    e.semi_major = x[2];
    e.semi_minor = x[3];
    e.angle = x[4];
    return -edge_step(frame_, e);
  }

 private:
  const cv::Mat& frame_;
  std::array<double, 5> low_, high_;
};

Ellipse refine(const cv::Mat& f, const Ellipse& start) {
  const double a = start.semi_major, b = start.semi_minor;
  const cv::Ptr<cv::DownhillSolver> solver = cv::DownhillSolver::create(
      cv::makePtr<Refinement>(
          f, std::array<double, 5>{start.center.x() - 5, start.center.y() - 5, 0.8 * a, 0.8 * b, start.angle - 0.5},
          std::array<double, 5>{start.center.x() + 5, start.center.y() + 5, 1.2 * a, 1.2 * b, start.angle + 0.5}),
      cv::Mat(std::vector<double>{0.5, 0.5, 0.5, 0.5, 0.05}).reshape(1, 1),
      cv::TermCriteria(cv::TermCriteria::MAX_ITER + cv::TermCriteria::EPS, 400, 1e-6));
  cv::Mat x = (cv::Mat_<double>(1, 5) << start.center.x(), start.center.y(), a, b, start.angle);
  solver->minimize(x);
  const double* v = x.ptr<double>();
  if (!std::isfinite(v[0] + v[1] + v[2] + v[3] + v[4])) return start;
  Ellipse e;
  e.center = Vec2(v[0], v[1]);
  e.semi_major = std::max(v[2], v[3]);
  e.semi_minor = std::min(v[2], v[3]);
  e.angle = v[2] >= v[3] ? v[4] : v[4] + 0.5 * std::numbers::pi;
  e.angle = std::remainder(e.angle, std::numbers::pi);
  return e;
}

}  // namespace

PupilResult track_starburst(const cv::Mat& frame, const cv::Mat& mask, const StarburstOptions& o,
                            double glint_threshold) {
  PupilResult r;
  cv::Mat f;
  cv::GaussianBlur(remove_glints(frame, mask, glint_threshold, 2), f, cv::Size(), 1.0);
  std::optional<Vec2> start = approximate_pupil_position(f, mask, 10.0);
  if (!start) {
    r.note = "the lens mask is empty";
    return r;
  }
  r.approximate_px = start;
  std::vector<Vec2> features;
  for (int it = 0; it < o.max_iterations; ++it) {
    features.clear();
    for (int k = 0; k < o.rays; ++k) {
      const std::optional<Vec2> p =
          march(f, mask, *start, unit(2.0 * std::numbers::pi * k / o.rays), o.edge_threshold);
      if (!p) continue;
      features.push_back(*p);
      const Vec2 back = *start - *p;
      const double heading = std::atan2(back.y(), back.x());
      const double spread = o.secondary_spread_deg * std::numbers::pi / 180.0;
      for (int j = 0; j < o.secondary_rays; ++j) {
        const double a = heading - spread + 2.0 * spread * (j + 0.5) / o.secondary_rays;
        if (const std::optional<Vec2> q = march(f, mask, *p, unit(a), o.edge_threshold))
          features.push_back(*q);
      }
    }
    if (features.empty()) break;
    Vec2 centre = Vec2::Zero();
    for (const Vec2& p : features) centre += p;
    centre /= static_cast<double>(features.size());
    const bool settled = (centre - *start).norm() < o.converge_px;
    start = centre;
    if (settled) break;
  }
  RansacOptions ransac;
  ransac.inlier_px = o.inlier_px;
  const EllipseFit fit = fit_ellipse_ransac(features, ransac);
  if (!fit.ellipse) {
    r.note = "no ellipse through the starburst features: " + fit.problem;
    return r;
  }
  r.state = EyeState::kVisible;
  r.ellipse = o.refine ? refine(f, *fit.ellipse) : *fit.ellipse;
  return r;
}

}  // namespace hmd::tracking::detail
