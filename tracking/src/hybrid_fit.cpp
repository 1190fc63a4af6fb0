// The hybrid detector's fits: the ellipse through a dark region's edges, robust to lashes and
// glints, the alternatives that explain a lid across the pupil, and the refinement.
#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Dense>

#include "hybrid.hpp"

namespace hmd::tracking::detail {
namespace {

constexpr double kPi = std::numbers::pi;
/// The ellipse through the edge points: the direct fit, trimmed twice to the points within
/// max(1 px, 3 robust σ); when that leaves under 85 % of them (a lid line, lashes), RANSAC at 1 px.
std::optional<EllipseFit> robust_fit(const std::vector<Vec2>& points, const HybridOptions& o) {
  if (points.size() < 8) return std::nullopt;
  EllipseFit fit = fit_ellipse_direct(points);
  std::vector<Vec2> inliers = points;
  for (int round = 0; round < 2 && fit.ellipse; ++round) {
    std::vector<double> d;
    for (const Vec2& p : points) d.push_back(ellipse_distance(*fit.ellipse, p));
    std::vector<double> sorted = d;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    const double limit = std::max(o.inlier_px, 3.0 * 1.4826 * sorted[sorted.size() / 2]);
    inliers.clear();
    for (size_t i = 0; i < points.size(); ++i)
      if (d[i] <= limit) inliers.push_back(points[i]);
    if (inliers.size() < 6) break;
    fit = fit_ellipse_direct(inliers);
  }
  if (!fit.ellipse || static_cast<double>(points_near(*fit.ellipse, points, o.inlier_px).size()) <
                          0.85 * static_cast<double>(points.size())) {
    RansacOptions r;
    r.inlier_px = o.inlier_px;
    r.min_inlier_fraction = o.min_arc_fraction;
    r.iterations = 150;
    const EllipseFit ransac = fit_ellipse_ransac(points, r);
    if (ransac.ellipse &&
        (!fit.ellipse || ransac.inliers >= static_cast<int>(points_near(*fit.ellipse, points, o.inlier_px).size())))
      fit = ransac;
  }
  if (!fit.ellipse) return std::nullopt;
  return fit;
}

/// The algebraic (Kåsa) circle through the points, as an ellipse: least squares of
/// x² + y² + D x + E y + F = 0.
EllipseFit fit_circle(const std::vector<Vec2>& points) {
  EllipseFit fit;
  if (points.size() < 3) return fit;
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  Vec2 mean = Vec2::Zero();
  for (const Vec2& p : points) mean += p / static_cast<double>(points.size());
  for (const Vec2& p : points) {
    const Vec2 q = p - mean;
    const Eigen::Vector3d row(q.x(), q.y(), 1.0);
    a += row * row.transpose();
    b -= row * q.squaredNorm();
  }
  const Eigen::Vector3d x = a.ldlt().solve(b);
  const Vec2 c(-0.5 * x[0], -0.5 * x[1]);
  const double r2 = c.squaredNorm() - x[2];
  if (!(r2 > 0.0)) return fit;
  Ellipse e;
  e.center = c + mean;
  e.semi_major = e.semi_minor = std::sqrt(r2);
  fit.ellipse = e;
  fit.inliers = static_cast<int>(points.size());
  return fit;
}

/// A lid across the pupil leaves a dark region whose border is the pupil's arc and the lid's line,
/// and the fit to all of it is the visible part's, not the pupil's. The alternatives: without each
/// run of consecutive edge points (in ray order) of a quarter or two fifths of them, the fit to the
/// rest, where the run lies inside it (the lid covers the pupil there).
std::vector<EllipseFit> without_a_run(const std::vector<Vec2>& points, const EllipseFit& all, const HybridOptions& o) {
  std::vector<EllipseFit> out;
  const size_t n = points.size();
  if (n < 16) return out;
  // The RMS distance of points from an ellipse.
  const auto rms = [](const Ellipse& e, const std::vector<Vec2>& q) {
    double sum = 0.0;
    for (const Vec2& p : q) sum += std::pow(ellipse_distance(e, p), 2);
    return std::sqrt(sum / static_cast<double>(q.size()));
  };
  const double rms_all = rms(*all.ellipse, points);
  for (double share : {0.25, 0.4, 0.55}) {
    const size_t len = static_cast<size_t>(share * static_cast<double>(n));
    for (size_t start = 0; start < n; start += std::max<size_t>(1, n / 12)) {
      std::vector<Vec2> kept, dropped;
      for (size_t i = 0; i < n; ++i) ((i + n - start) % n < len ? dropped : kept).push_back(points[i]);
      EllipseFit fit = fit_ellipse_direct(kept);
      // A short arc determines a circle better than an ellipse.
      if (share > 0.5 || !fit.ellipse) fit = fit_circle(kept);
      if (!fit.ellipse) continue;
      const Ellipse& r = *fit.ellipse;
      const double c = std::cos(r.angle), sn = std::sin(r.angle);
      int inside = 0;
      for (const Vec2& p : dropped) {
        const Vec2 d = p - r.center;
        const double u = (c * d.x() + sn * d.y()) / r.semi_major, v = (-sn * d.x() + c * d.y()) / r.semi_minor;
        inside += u * u + v * v < 0.9;
      }
      if (inside < 0.8 * static_cast<double>(dropped.size())) continue;
      if (static_cast<double>(points_near(r, kept, o.inlier_px).size()) < 0.8 * static_cast<double>(kept.size()))
        continue;
      // Points that one ellipse already explains to within their noise are the pupil's own.
      if (!(rms_all > o.lid_rms_ratio * rms(r, kept))) continue;
      out.push_back(fit);
    }
  }
  return out;
}

/// The ellipse of `shape`'s axes and angle whose centre best fits the points (Gauss–Newton on their
/// distances from `shape`'s centre on), refitted twice to those within 2 px, then 1 px.
std::optional<EllipseFit> fit_centre_with_shape(const std::vector<Vec2>& points, const Ellipse& shape,
                                                const HybridOptions& o) {
  Ellipse e = shape;
  std::vector<Vec2> used = points;
  for (double limit : {2.0, o.inlier_px}) {
    for (int it = 0; it < 6; ++it) {
      Eigen::Matrix2d jtj = Eigen::Matrix2d::Zero();
      Eigen::Vector2d jtr = Eigen::Vector2d::Zero();
      const double c = std::cos(e.angle), sn = std::sin(e.angle);
      for (const Vec2& p : used) {
        // The radial residual in the ellipse's own scaled frame, and its gradient in the centre.
        const Vec2 d = p - e.center;
        const double u = (c * d.x() + sn * d.y()) / e.semi_major, v = (-sn * d.x() + c * d.y()) / e.semi_minor;
        const double rho = std::hypot(u, v);
        if (rho < 1e-9) continue;
        const double scale = std::sqrt(e.semi_major * e.semi_minor);
        const double res = (rho - 1.0) * scale;
        const Eigen::Vector2d du(-c / e.semi_major, -sn / e.semi_major), dv(sn / e.semi_minor, -c / e.semi_minor);
        const Eigen::Vector2d j = scale * (u * du + v * dv) / rho;
        jtj += j * j.transpose();
        jtr += j * res;
      }
      if (jtj.determinant() < 1e-12) return std::nullopt;
      const Eigen::Vector2d step = jtj.ldlt().solve(jtr);
      e.center -= Vec2(step.x(), step.y());
      if (step.norm() < 1e-4) break;
    }
    used = points_near(e, points, limit);
    if (used.size() < 5) return std::nullopt;
  }
  EllipseFit fit;
  fit.ellipse = e;
  fit.inliers = static_cast<int>(used.size());
  double sum = 0.0;
  for (const Vec2& p : used) sum += std::pow(ellipse_distance(e, p), 2);
  fit.rms_px = std::sqrt(sum / static_cast<double>(used.size()));
  return fit;
}

}  // namespace

PupilFit refine(const cv::Mat& smooth, double frame_side, EllipseFit fit, std::vector<Vec2> points, double pupil,
           double surround, bool behind_lid, const Ellipse* shape, const HybridOptions& o) {
  const double min_step = 0.6 * o.rise_fraction * (surround - pupil);
  const double glint_level = glint_threshold(surround);
  const int rays = o.rays;
  // Until it settles (a fiftieth of a pixel), at most four times: a start a few pixels off (the last
  // frame's pupil after a small saccade) sees part of the outline in the first passes.
  for (int pass = 0; pass < 4; ++pass) {
    const Ellipse e = *fit.ellipse;
    std::vector<Vec2> refined = points_near(e, edges_across(smooth, e, 2 * rays, 3.0, min_step, glint_level), 1.5);
    if (refined.size() < 8) break;
    const std::optional<EllipseFit> f2 = shape ? fit_centre_with_shape(refined, e, o) : robust_fit(refined, o);
    if (!f2) break;
    fit = *f2;
    points = refined;
    if (pass >= 1 && (fit.ellipse->center - e.center).norm() < 0.05 &&
        std::abs(fit.ellipse->semi_major - e.semi_major) < 0.05)
      break;
  }
  PupilFit out;
  out.ellipse = *fit.ellipse;
  out.rms_px = fit.rms_px;
  out.contrast = (surround - pupil) / (surround + pupil + 1e-3);
  const Outline outline = outline_evidence(smooth, out.ellipse, pupil, surround);
  out.support = outline.supported;
  out.covered = outline.covered;
  out.coverage = angular_coverage(points_near(out.ellipse, points, o.inlier_px), out.ellipse.center, 16);
  out.size = out.ellipse.semi_major / frame_side;
  out.behind_lid = behind_lid;
  out.confidence = pupil_probability(out);
  return out;
}

std::vector<PupilFit> fit_candidate(const cv::Mat& smooth, double frame_side, const Candidate& cand,
                               const Ellipse* previous, const HybridOptions& o, std::string& why) {
  const double r = cand.radius_px;
  const double pupil = annulus_quantile(smooth, cand.center, 0.0, 0.6 * r, 0.1);
  const double surround = annulus_quantile(smooth, cand.center, 1.4 * r, 2.2 * r, 0.5);
  if (!(surround - pupil >= o.min_contrast)) {
    why = "no dark region stands out from its surround";
    return {};
  }
  // The seed: the centroid of the darkest pixels within 0.8 r of the candidate.
  const double darkest = pupil + 0.15 * (surround - pupil);
  Vec2 seed = Vec2::Zero();
  int count = 0;
  const int reach = static_cast<int>(0.8 * r) + 1;
  const int cx = static_cast<int>(std::lround(cand.center.x())), cy = static_cast<int>(std::lround(cand.center.y()));
  for (int y = std::max(0, cy - reach); y <= std::min(smooth.rows - 1, cy + reach); ++y)
    for (int x = std::max(0, cx - reach); x <= std::min(smooth.cols - 1, cx + reach); ++x)
      if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= reach * reach && smooth.at<float>(y, x) < darkest) {
        seed += Vec2(x, y);
        ++count;
      }
  if (count < 3) {
    why = "the candidate's centre is not dark";
    return {};
  }
  seed /= count;
  const double rise = pupil + o.rise_fraction * (surround - pupil);
  const double min_step = 0.6 * o.rise_fraction * (surround - pupil);
  const double glint_level = glint_threshold(surround);
  const int rays = o.rays;
  std::vector<Vec2> points;
  for (int k = 0; k < rays; ++k) {
    const double t = 2.0 * kPi * k / rays;
    const Vec2 dir(std::cos(t), std::sin(t));
    const std::optional<double> crossing = first_rise(smooth, seed, dir, 2.5 * r, rise, glint_level);
    if (!crossing) continue;
    if (const std::optional<double> rho =
            edge_on_ray(smooth, seed, dir, std::max(0.5, *crossing - 2.0), *crossing + 2.0, min_step, glint_level))
      points.push_back(seed + *rho * dir);
  }
  // A pupil's border crosses most rays; a quarter of them is no pupil's.
  std::optional<EllipseFit> fit;
  if (4 * static_cast<int>(points.size()) >= rays) fit = robust_fit(points, o);
  if (!fit) {
    why = "too few edge points round the dark region";
    return {};
  }
  // No pupil is a sliver (a pupil seen 75° off axis) or larger than the largest sought.
  const Ellipse& first = *fit->ellipse;
  if (first.semi_minor < 0.25 * first.semi_major || first.semi_major > o.max_pupil_diameter * frame_side ||
      first.semi_minor < 1.0) {
    why = "the dark region's edges make no pupil's ellipse";
    return {};
  }
  std::vector<PupilFit> fits = {refine(smooth, frame_side, *fit, points, pupil, surround, false, nullptr, o)};
  // The last frame's pupil, moved to fit these edges: a lid coming down leaves its size and shape.
  if (previous)
    if (const std::optional<EllipseFit> kept = fit_centre_with_shape(points, *previous, o))
      fits.push_back(refine(smooth, frame_side, *kept, points, pupil, surround, true, previous, o));
  const bool sure = std::any_of(fits.begin(), fits.end(), [&](const PupilFit& f) { return f.confidence >= o.sure; });
  // No lid to look for: a whole or a sure pupil, or an outline that is mostly not a pupil's.
  if (fits.front().support >= o.whole_support || fits.front().support < 0.5 || sure) return fits;
  // The lid alternatives, ranked by what the image says of their outlines before refining; the
  // two best are refined.
  std::vector<std::pair<double, EllipseFit>> ranked;
  for (const EllipseFit& cut : without_a_run(points, *fit, o)) {
    const Outline outline = outline_evidence(smooth, *cut.ellipse, pupil, surround);
    ranked.emplace_back(outline.supported + o.covered_weight * outline.covered, cut);
  }
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  for (size_t k = 0; k < std::min<size_t>(2, ranked.size()); ++k)
    fits.push_back(refine(smooth, frame_side, ranked[k].second, points, pupil, surround, true, nullptr, o));
  return fits;
}

}  // namespace hmd::tracking::detail
