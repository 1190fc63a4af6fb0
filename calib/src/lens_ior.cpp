#include "hmd/calib/lens_ior.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <numbers>

#include <nlopt.hpp>
#include <opencv2/imgproc.hpp>

#include "hmd/tracking/ellipse_fit.hpp"
#include "hmd/core/error.hpp"
#include "hmd/tracking/image_sampling.hpp"

namespace hmd::calib {

using optics::Vec2;

namespace {

constexpr int kAzimuths = 360;         // radial profiles measured
constexpr int kModelAzimuths = 8;      // radii synthesised per edge
constexpr double kProfileStep = 0.25;  // px

/// The centre of the rings: the mean centre of the closed contours of the thresholded image that are
/// round (axis ratio > 0.9) and centred within 20 px of the principal point.
std::optional<Vec2> ring_centre(const cv::Mat& grey8, const optics::Camera& camera) {
  cv::Mat binary;
  cv::threshold(grey8, binary, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(binary, contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  Vec2 sum = Vec2::Zero();
  int n = 0;
  for (const std::vector<cv::Point>& c : contours) {
    if (c.size() < 40) continue;
    std::vector<Vec2> pts;
    for (const cv::Point& p : c) pts.emplace_back(p.x, p.y);
    const tracking::EllipseFit fit = tracking::fit_ellipse_direct(pts);
    if (!fit.ellipse || fit.ellipse->semi_minor < 0.9 * fit.ellipse->semi_major) continue;
    if ((fit.ellipse->center - Vec2(camera.cx, camera.cy)).norm() > 20.0) continue;
    sum += fit.ellipse->center;
    ++n;
  }
  if (n == 0) return std::nullopt;
  return Vec2(sum / n);
}

}  // namespace

std::vector<double> measure_ring_radii(const cv::Mat& grey, const optics::Camera& camera) {
  CV_Assert(grey.type() == CV_8UC1);
  const std::optional<Vec2> centre = ring_centre(grey, camera);
  if (!centre) return {};
  cv::Mat f;
  grey.convertTo(f, CV_32F);
  // Along each radial profile, every crossing of the midpoint between the darkest and brightest
  // values within ±4 px, interpolated linearly (sub-pixel and independent of vignetting).
  std::vector<double> crossings;
  for (int a = 0; a < kAzimuths; ++a) {
    const double phi = 2.0 * std::numbers::pi * a / kAzimuths;
    std::vector<float> profile;
    for (double r = 0;; r += kProfileStep) {
      const float v = tracking::bilinear(f, centre->x() + r * std::cos(phi), centre->y() + r * std::sin(phi));
      if (std::isnan(v)) break;
      profile.push_back(v);
    }
    const int w = static_cast<int>(4.0 / kProfileStep);
    for (int i = w; i + 1 + w < static_cast<int>(profile.size()); ++i) {
      const auto [lo, hi] = std::minmax_element(profile.begin() + i - w, profile.begin() + i + w + 1);
      if (*hi - *lo < 40.0f) continue;  // no edge: less than 40 of 255 levels of contrast
      const float mid = 0.5f * (*lo + *hi);
      if ((profile[i] - mid) * (profile[i + 1] - mid) < 0.0f ||
          (profile[i] == mid && profile[i + 1] != mid)) {
        const double t = (mid - profile[i]) / (profile[i + 1] - profile[i]);
        crossings.push_back((i + t) * kProfileStep);
      }
    }
  }
  // Edges: clusters of crossings within 1.5 px of each other seen at ≥ 90 % of the azimuths; each
  // edge's radius is its cluster's mean.
  std::sort(crossings.begin(), crossings.end());
  std::vector<double> radii;
  for (size_t i = 0; i < crossings.size();) {
    size_t j = i + 1;
    while (j < crossings.size() && crossings[j] - crossings[j - 1] < 1.5) ++j;
    if (j - i >= static_cast<size_t>(0.9 * kAzimuths)) {
      double sum = 0.0;
      for (size_t k = i; k < j; ++k) sum += crossings[k];
      radii.push_back(sum / static_cast<double>(j - i));
    }
    i = j;
  }
  return radii;
}

std::optional<double> model_ring_radius(const sim::IorBench& bench, const optics::System& lens,
                                        const optics::Chain& chain, int edge) {
  const double target = bench.ring_radii[edge];
  const Vec2 centre(bench.camera.cx, bench.camera.cy);
  double sum = 0.0;
  for (int a = 0; a < kModelAzimuths; ++a) {
    const double phi = 2.0 * std::numbers::pi * (a + 0.5) / kModelAzimuths;
    const Vec2 dir(std::cos(phi), std::sin(phi));
    const auto radius_at = [&](double rho) -> std::optional<double> {
      const std::optional<Vec2> p = sim::bench_pattern_point(bench, lens, chain, centre + rho * dir);
      return p ? std::optional<double>(p->norm()) : std::nullopt;
    };
    // March out in 2 px steps until the ray lands beyond the edge, then bisect (the landing radius
    // grows with the image radius inside the lens's aperture).
    double lo = 0.0, hi = 0.0;
    for (;;) {
      hi = lo + 2.0;
      const std::optional<double> r = radius_at(hi);
      if (!r) return std::nullopt;  // the aperture (or the sensor) ends first
      if (*r >= target) break;
      lo = hi;
      if (hi > bench.camera.width + bench.camera.height) return std::nullopt;
    }
    for (int k = 0; k < 50 && hi - lo > 1e-9; ++k) {
      const double mid = 0.5 * (lo + hi);
      const std::optional<double> r = radius_at(mid);
      if (!r) return std::nullopt;
      (*r < target ? lo : hi) = mid;
    }
    sum += 0.5 * (lo + hi);
  }
  return sum / kModelAzimuths;
}

std::string IorFitOptions::validate() const {
  if (!(min_ior >= 1.0 && max_ior > min_ior && max_ior < 3.0)) return "need 1 <= min IOR < max IOR < 3";
  return "";
}

IorFit fit_lens_ior(const std::vector<IorView>& views, const optics::System& lens, double wavelength_nm,
                    const IorFitOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (const std::string why = options.validate(); !why.empty()) throw InputError("calibrate ior: " + why);
  // Match each view's measured radii to the pattern's edges in order from the centre. The outermost
  // measured one is left out: it may be the lens rim, where the pattern ends against the black holder.
  struct Match {
    size_t view;
    int edge;
    double measured;
  };
  std::vector<Match> matches;
  for (size_t v = 0; v < views.size(); ++v) {
    const std::vector<double>& r = views[v].measured_px;
    const size_t use = std::min(r.size() > 1 ? r.size() - 1 : r.size(), views[v].bench.ring_radii.size());
    for (size_t e = 0; e < use; ++e) matches.push_back({v, static_cast<int>(e), r[e]});
  }
  const double n0 = 0.5 * (options.min_ior + options.max_ior);
  if (matches.empty())
    throw InputError(
        "calibrate ior: no ring edge was found in the captures (is the pattern in view, and lit?)");

  IorFit out;
  const auto residuals = [&](double n) {
    const optics::Chain chain = sim::bench_lens(lens, wavelength_nm, n);
    std::vector<double> r;
    for (const Match& m : matches) {
      const std::optional<double> model = model_ring_radius(views[m.view].bench, lens, chain, m.edge);
      r.push_back(model ? *model - m.measured : 1e3);  // an edge this IOR would not show: a large miss
    }
    return r;
  };
  const auto cost = [&](double n) {
    double sum = 0.0;
    for (const double r : residuals(n)) sum += r * r;
    return sum;
  };
  // NLopt calls back through a plain function: the cost and the evaluation count behind a pointer.
  std::function<double(double)> objective = [&](double n) {
    ++out.evaluations;
    return cost(n);
  };
  nlopt::opt opt(nlopt::LN_BOBYQA, 1);
  opt.set_lower_bounds(options.min_ior);
  opt.set_upper_bounds(options.max_ior);
  opt.set_min_objective([](const std::vector<double>& x, std::vector<double>&,
                           void* f) { return (*static_cast<std::function<double(double)>*>(f))(x[0]); },
                        &objective);
  opt.set_xtol_abs(1e-7);
  opt.set_initial_step(0.02);
  opt.set_maxeval(200);
  std::vector<double> x{n0};
  double best = 0.0;
  try {
    opt.optimize(x, best);
  } catch (const nlopt::roundoff_limited&) {
    // converged as far as doubles allow; keep x
  }
  out.ior = x[0];
  const std::vector<double> r = residuals(out.ior);
  out.edges = static_cast<int>(r.size());
  double sse = 0.0;
  for (const double e : r) sse += e * e;
  out.rms_px = std::sqrt(sse / out.edges);
  // σ_n from the linearised fit: σ_ρ² (N − 1 degrees of freedom) over Σ (∂ρ/∂n)².
  const double h = 1e-5;
  const std::vector<double> up = residuals(out.ior + h), down = residuals(out.ior - h);
  double sensitivity = 0.0;
  for (size_t i = 0; i < r.size(); ++i) sensitivity += std::pow((up[i] - down[i]) / (2 * h), 2);
  out.stddev = out.edges > 1 && sensitivity > 0 ? std::sqrt(sse / (out.edges - 1) / sensitivity) : 0.0;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace hmd::calib
