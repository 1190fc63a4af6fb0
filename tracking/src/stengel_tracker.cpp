// The paper's tracker, Stengel et al. 2015 §5, Alg. 1–5. Where the paper leaves a detail open the
// choice is named here and in docs/tracking.md.
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "blobs.hpp"
#include "hmd/tracking/stengel.hpp"
#include "pupil_methods.hpp"

namespace hmd::tracking {
namespace {

cv::Mat disc(int diameter) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, {diameter, diameter});
}

/// The square of half-size `half` round p, clipped to the frame.
cv::Rect window_round(const Vec2& p, int half, cv::Size size) {
  const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
  return cv::Rect(x - half, y - half, 2 * half + 1, 2 * half + 1) & cv::Rect(0, 0, size.width, size.height);
}

/// The share of 16 equal sectors of eccentric anomaly round `e` that hold a point within `inlier_px`.
double arc_coverage(const Ellipse& e, const std::vector<Vec2>& points, double inlier_px) {
  constexpr int kSectors = 16;
  std::array<bool, kSectors> hit{};
  const double c = std::cos(e.angle), s = std::sin(e.angle);
  for (const Vec2& p : points) {
    if (ellipse_distance(e, p) > inlier_px) continue;
    const Vec2 d = p - e.center;
    const double t =
        std::atan2((-s * d.x() + c * d.y()) / e.semi_minor, (c * d.x() + s * d.y()) / e.semi_major);
    const int k = static_cast<int>((t + std::numbers::pi) / (2.0 * std::numbers::pi) * kSectors);
    hit[static_cast<size_t>(std::clamp(k, 0, kSectors - 1))] = true;
  }
  return static_cast<double>(std::count(hit.begin(), hit.end(), true)) / kSectors;
}

/// The free fit: RANSAC on the cleaned points `kept`, so that the points a dark lid margin, lashes
/// or the lid line put on the contour do not bend it, then the direct fit to every contour point
/// within the inlier distance of the winner.
EllipseFit free_fit(const std::vector<Vec2>& contour, const std::vector<Vec2>& kept,
                    const RansacOptions& ransac) {
  const EllipseFit fit = fit_ellipse_ransac(kept, ransac);
  if (!fit.ellipse) return fit;
  const EllipseFit refit = fit_ellipse_direct(points_near(*fit.ellipse, contour, ransac.inlier_px));
  return refit.ellipse ? refit : fit;
}

/// The outward unit normal of `e` at (or near) p.
Vec2 ellipse_normal(const Ellipse& e, const Vec2& p) {
  const double c = std::cos(e.angle), s = std::sin(e.angle);
  const Vec2 d = p - e.center;
  const double u = (c * d.x() + s * d.y()) / (e.semi_major * e.semi_major),
               v = (-s * d.x() + c * d.y()) / (e.semi_minor * e.semi_minor);
  return Vec2(c * u - s * v, s * u + c * v).normalized();
}

/// Ours, with a shape prior. First the ellipse of the prior's shape through the points, by RANSAC,
/// three times, each with the shape looked up where the last fit put the centre and for its size
/// (first at the points' mean, for the middle radius), its size held to the prior's radii. Then
/// the least-squares fit near that shape (fit_ellipse_near_shape) to the points within twice the
/// inlier distance of it, again to those within the inlier distance of that fit, and once more with
/// the pixel-centre correction.
EllipseFit fit_with_prior(const std::vector<Vec2>& points, const CroppedShapePrior& prior,
                          RansacOptions ransac, const StengelConstants& c) {
  Vec2 center = Vec2::Zero();
  for (const Vec2& p : points) center += p / static_cast<double>(points.size());
  const double cap_px = ransac.max_semi_major_px;
  double radius_mm = 0.5 * (c.prior_min_radius_mm + c.prior_max_radius_mm);
  EllipseFit fit;
  PupilShape used;
  for (int round = 0; round < 3; ++round) {
    PupilShape shape;
    shape = prior.prior.at(center + prior.offset, radius_mm);
    // The semi-major axis of a pupil of radius R mm: R px_per_mm / √λ_min(M).
    const double major_per_mm =
        shape.px_per_mm /
        std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(shape.metric).eigenvalues().x());
    ransac.min_semi_major_px = c.prior_min_radius_mm * major_per_mm;
    ransac.max_semi_major_px = std::min(cap_px, c.prior_max_radius_mm * major_per_mm);
    EllipseFit next = fit_shaped_ellipse_ransac(points, shape.metric, ransac);
    if (!next.ellipse) {
      if (round == 0) return next;
      break;  // a later look-up that finds nothing keeps the last fit, and its shape
    }
    fit = next;
    used = shape;
    center = fit.ellipse->center;
    radius_mm = std::sqrt(fit.ellipse->semi_major * fit.ellipse->semi_minor) / shape.px_per_mm;
  }
  const Eigen::Matrix2d& metric = used.metric;
  for (const double limit : {2.0 * c.ellipse_inlier_px, c.ellipse_inlier_px})
    if (EllipseFit near_shape = fit_ellipse_near_shape(points_near(*fit.ellipse, points, limit), *fit.ellipse,
                                                       metric, c.prior_shape_sigma, c.prior_edge_sigma_px);
        near_shape.ellipse)
      fit = near_shape;
  // The contour's points are the centres of the region's border pixels, half a pixel inside the
  // thresholded edge: moved out along the fit's normal, they are fitted once more.
  std::vector<Vec2> edge = points_near(*fit.ellipse, points, c.ellipse_inlier_px);
  for (Vec2& p : edge) p += 0.5 * ellipse_normal(*fit.ellipse, p);
  if (EllipseFit on_edge =
          fit_ellipse_near_shape(edge, *fit.ellipse, metric, c.prior_shape_sigma, c.prior_edge_sigma_px);
      on_edge.ellipse)
    fit = on_edge;
  return fit;
}

/// The contour clean-up of Alg. 4 (lines 12–13) and the fit (free_fit). Candidates need an axis
/// ratio ≥ 0.45 and a semi-major axis no longer than 0.3 of the lens region's smaller side (an 8 mm
/// pupil spans about 0.2 of the eye region the lens shows, and the lens magnifies towards its rim).
/// With a prior, the free fit stands when its inliers cover at least `free_fit_coverage` of it (so
/// much of the pupil's own contour needs no model); otherwise fit_with_prior's.
std::optional<Ellipse> clean_and_fit(const std::vector<Vec2>& contour, cv::Size region,
                                     const StengelConstants& c, const CroppedShapePrior* prior,
                                     std::string& note) {
  const std::vector<Vec2> kept = remove_colinear_points(remove_close_points(contour, c.close_point_px),
                                                        c.colinear_span, c.colinear_radius);
  RansacOptions ransac;
  ransac.inlier_px = c.ellipse_inlier_px;
  ransac.iterations = 500;
  ransac.min_axis_ratio = 0.45;
  ransac.min_inlier_fraction = c.min_arc_fraction;
  ransac.max_semi_major_px = 0.3 * std::min(region.width, region.height);
  const EllipseFit free = free_fit(contour, kept, ransac);
  if (prior &&
      !(free.ellipse && arc_coverage(*free.ellipse, kept, c.ellipse_inlier_px) >= c.free_fit_coverage)) {
    const EllipseFit fit = kept.empty() ? EllipseFit{} : fit_with_prior(kept, *prior, ransac, c);
    if (fit.ellipse) return fit.ellipse;
    note = "the pupil contour gives no ellipse of the prior's shape: " +
           (kept.empty() ? std::string("no contour points") : fit.problem);
    return std::nullopt;
  }
  if (!free.ellipse) note = "the pupil contour gives no ellipse: " + free.problem;
  return free.ellipse;
}

}  // namespace

std::optional<Vec2> approximate_pupil_position(const cv::Mat& frame, const cv::Mat& mask, double gamma) {
  // (1 − I)^γ tabulated at 4097 levels of I (linear interpolation would change nothing that
  // matters: the frames hold at most 2^16 grey levels and p̃ is only a first guess), so that the
  // loop over the lens region vectorises; std::pow per pixel was most of the tracker's time.
  constexpr int kLevels = 4096;
  std::array<float, kLevels + 1> weight{};
  for (int i = 0; i <= kLevels; ++i)
    weight[i] = static_cast<float>(std::pow(1.0 - static_cast<double>(i) / kLevels, gamma));
  double sx = 0.0, sy = 0.0, sw = 0.0;
  for (int y = 0; y < frame.rows; ++y) {
    const float* f = frame.ptr<float>(y);
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    float row_w = 0.0f, row_x = 0.0f;
    for (int x = 0; x < frame.cols; ++x) {
      const float level = std::clamp(f[x], 0.0f, 1.0f) * static_cast<float>(kLevels) + 0.5f;
      const float w = m[x] ? weight[static_cast<size_t>(level)] : 0.0f;
      row_w += w;
      row_x += w * static_cast<float>(x);
    }
    sx += row_x;
    sy += static_cast<double>(row_w) * y;
    sw += row_w;
  }
  if (sw <= 0.0) return std::nullopt;
  return Vec2(sx / sw, sy / sw);
}

double window_mean(const cv::Mat& frame, const Vec2& p, int window_px) {
  const cv::Rect r = window_round(p, window_px / 2, frame.size());
  return r.area() > 0 ? cv::mean(frame(r))[0] : 1.0;
}

Occlusion pupil_occlusion(const cv::Mat& frame, const cv::Mat& mask, const Vec2& p,
                          const StengelConstants& c) {
  // Everything is local to the ROI: work on a crop wide enough for the filters' reach.
  const cv::Rect crop = window_round(p, c.roi_radius_px + c.k_minmax + c.glint_dilate_px + 4, frame.size());
  const cv::Mat image = frame(crop), lens = mask(crop);
  const cv::Mat no_glints = remove_glints(image, lens, c.t_glint, c.glint_dilate_px);
  // Lashes are dark, thin lines: the opening (minimum, then maximum) of the inverted image removes
  // them, which is the closing of the image itself.
  const cv::Mat square = cv::getStructuringElement(cv::MORPH_RECT, {c.k_minmax, c.k_minmax});
  cv::Mat inverted = 1.0 - no_glints, opened;
  cv::morphologyEx(inverted, opened, cv::MORPH_OPEN, square);
  cv::Mat delta = cv::abs(opened - inverted);

  cv::Mat roi = cv::Mat::zeros(image.size(), CV_8UC1);
  cv::circle(
      roi,
      cv::Point(static_cast<int>(std::lround(p.x())) - crop.x, static_cast<int>(std::lround(p.y())) - crop.y),
      c.roi_radius_px, cv::Scalar(255), cv::FILLED);
  roi &= lens;
  Occlusion o;
  const int n = cv::countNonZero(roi);
  if (n == 0) return o;
  double top = 0.0;
  cv::minMaxLoc(delta, nullptr, &top, nullptr, nullptr, roi);
  if (top > 0.0) o.m1 = cv::mean(delta, roi)[0] / top;
  cv::Mat band = (no_glints - c.tonal_low) * (1.0 / (c.tonal_high - c.tonal_low));
  band = cv::min(cv::max(band, 0.0), 1.0);
  o.m2 = cv::mean(band, roi)[0];
  o.theta = 0.5 * (c.w1 * o.m1 + c.w2 * o.m2);
  return o;
}

std::optional<double> brightest_local_minimum(const cv::Mat& bright_pupil, const cv::Mat& mask, int bins,
                                              int median_radius) {
  std::vector<int> counts(static_cast<size_t>(bins) + 1, 0);  // the last slot takes masked-out pixels
  const auto top = static_cast<float>(bins - 1), scale = static_cast<float>(bins);
  for (int y = 0; y < bright_pupil.rows; ++y) {
    const float* f = bright_pupil.ptr<float>(y);
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < bright_pupil.cols; ++x)
      ++counts[m[x] ? static_cast<size_t>(std::clamp(f[x] * scale, 0.0f, top)) : static_cast<size_t>(bins)];
  }
  const std::vector<double> h(counts.begin(), counts.end() - 1);
  std::vector<double> smooth(h.size());
  std::vector<double> window;
  for (int i = 0; i < bins; ++i) {
    window.clear();
    for (int k = -median_radius; k <= median_radius; ++k) window.push_back(h[std::clamp(i + k, 0, bins - 1)]);
    std::nth_element(window.begin(), window.begin() + median_radius, window.end());
    smooth[i] = window[median_radius];
  }
  // From the brightest occupied bin: climb the brightest peak, then descend into its valley.
  int i = bins - 1;
  while (i > 0 && smooth[i] == 0.0) --i;
  while (i > 0 && smooth[i - 1] >= smooth[i]) --i;
  while (i > 0 && smooth[i - 1] < smooth[i]) --i;  // a flat valley: its brightest bin
  if (i == 0) return std::nullopt;
  return (i + 0.5) / bins;
}

std::vector<Vec2> remove_close_points(const std::vector<Vec2>& contour, double min_distance_px) {
  std::vector<Vec2> kept;
  for (const Vec2& p : contour)
    if (kept.empty() || (p - kept.back()).norm() >= min_distance_px) kept.push_back(p);
  while (kept.size() > 1 && (kept.back() - kept.front()).norm() < min_distance_px) kept.pop_back();
  return kept;
}

std::vector<Vec2> remove_colinear_points(const std::vector<Vec2>& contour, int span, double radius_factor) {
  const size_t n = contour.size();
  if (n < 3 || span < 1) return contour;
  Eigen::AlignedBox2d box;
  for (const Vec2& p : contour) box.extend(p);
  const double limit = radius_factor * 0.5 * box.diagonal().norm();
  const auto k = static_cast<size_t>(span) % n;
  std::vector<Vec2> kept;
  for (size_t i = 0; i < n; ++i) {
    // The circle through the point and its neighbours `span` kept points away on either side:
    // R = |a| |b| |c| / (2 |a × b|) for the triangle's sides.
    const Vec2 before = contour[(i + n - k) % n], after = contour[(i + k) % n];
    const Vec2 a = contour[i] - before, b = after - contour[i], c = after - before;
    const double cross = std::abs(a.x() * b.y() - a.y() * b.x());
    if (2.0 * cross * limit >= a.norm() * b.norm() * c.norm()) kept.push_back(contour[i]);
  }
  return kept;
}

std::optional<Ellipse> detect_visible_pupil(const cv::Mat& frame, const cv::Mat& mask,
                                            const StengelConstants& c, std::string& note,
                                            const CroppedShapePrior* prior) {
  const cv::Mat bright = 1.0 - frame;
  const std::optional<double> h = brightest_local_minimum(bright, mask, c.histogram_bins, c.histogram_median);
  if (!h) {
    note = "the histogram has no valley below its darkest peak";
    return std::nullopt;
  }
  cv::Mat segment = (bright > *h) & mask;
  // Fig. 8 (c)–(d): the binarised pupil is cleaned morphologically before the blobs; an opening
  // (size chosen: a 5 px disc) cuts the thin dark bridges (the limbus, lashes) that would join
  // the pupil to other dark regions.
  cv::morphologyEx(segment, segment, cv::MORPH_OPEN, disc(c.segment_open_px));
  const std::vector<cv::Point> pupil =
      detail::largest_with_merge(detail::find_blobs(segment), c.hull_fraction, c.min_solidity);
  if (pupil.empty()) {
    note = "no pixel is darker than the histogram threshold";
    return std::nullopt;
  }
  // Ours: the merged blob's outer contour, not its convex hull: the hull of a pupil joined to a dark
  // lid margin is mostly the margin's corners; the contour keeps the pupil's own arc for RANSAC.
  return clean_and_fit(detail::outer_contour(detail::region_of(pupil, frame.size())), frame.size(), c, prior,
                       note);
}

std::optional<Ellipse> detect_occluded_pupil(const cv::Mat& frame, const cv::Mat& mask, const Vec2& p,
                                             const Vec2& eye_center_px, double frame_diagonal_px,
                                             const StengelConstants& c, std::string& note,
                                             const CroppedShapePrior* prior) {
  cv::Mat bright = 1.0 - frame, blurred;
  cv::GaussianBlur(bright, blurred, cv::Size(), c.unsharp_sigma_px);
  cv::Mat sharp = 2.0 * bright - blurred, filtered;
  cv::erode(sharp, filtered, disc(c.k_min));
  double lo = 0.0, hi = 0.0;
  cv::minMaxLoc(filtered, &lo, &hi, nullptr, nullptr, mask);
  if (hi <= lo) {
    note = "the filtered lens region is flat";
    return std::nullopt;
  }
  const cv::Mat normalised = (filtered - lo) * (1.0 / (hi - lo));
  // t_Pupil with the distance in units of the frame's diagonal, read as how far below the darkest
  // value (1 in this bright-pupil image) a pupil pixel may be.
  const double t = c.t_pupil_base + std::sqrt((p - eye_center_px).norm() / frame_diagonal_px);
  const cv::Mat segment = (normalised > 1.0 - t) & mask;
  const std::vector<cv::Point> fragments =
      detail::largest_with_merge(detail::find_blobs(segment), c.hull_fraction, c.min_solidity);
  if (fragments.empty()) {
    note = "no pupil fragment passes the position-dependent threshold";
    return std::nullopt;
  }
  // The hull of the fragments, grown back by the minimum filter's kernel (the paper's erosion of
  // the inverted image), then its outer contour, cleaned and fitted as in Alg. 4.
  std::vector<cv::Point> hull;
  cv::convexHull(fragments, hull);
  cv::Mat region = cv::Mat::zeros(frame.size(), CV_8UC1);
  cv::fillConvexPoly(region, hull, cv::Scalar(255));
  cv::dilate(region, region, disc(c.k_min));
  return clean_and_fit(detail::outer_contour(region & mask), frame.size(), c, prior, note);
}

namespace detail {

PupilResult track_stengel(const cv::Mat& frame, const cv::Mat& mask, const Vec2& eye_center_px,
                          double frame_diagonal_px, const StengelConstants& c,
                          const CroppedShapePrior* prior) {
  PupilResult r;
  r.approximate_px = approximate_pupil_position(frame, mask, c.gamma);
  if (!r.approximate_px) {
    r.note = "the lens mask is empty";
    return r;
  }
  if (window_mean(frame, *r.approximate_px, c.visibility_window_px) > c.t_visibility) {
    r.state = EyeState::kClosed;
    return r;
  }
  const Occlusion o = pupil_occlusion(frame, mask, *r.approximate_px, c);
  r.occlusion_score = o.theta;
  if (o.theta < c.t_occlude) {
    r.state = EyeState::kVisible;
    r.ellipse = detect_visible_pupil(frame, mask, c, r.note, prior);
  } else {
    r.state = EyeState::kPartiallyOccluded;
    r.ellipse = detect_occluded_pupil(frame, mask, *r.approximate_px, eye_center_px, frame_diagonal_px, c,
                                      r.note, prior);
  }
  return r;
}

}  // namespace detail
}  // namespace hmd::tracking
