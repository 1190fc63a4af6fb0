// The hybrid detector's image measurements: grey levels round a point, sub-pixel edges along rays,
// and what the image says of an ellipse's outline.
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "hybrid.hpp"
#include "hmd/tracking/image_sampling.hpp"

namespace hmd::tracking::detail {
namespace {
constexpr double kPi = std::numbers::pi;
}  // namespace

double annulus_quantile(const cv::Mat& f, const Vec2& c, double r0, double r1, double q) {
  std::vector<float> v;
  const int step = std::max(1, static_cast<int>(r1 / 12.0));
  const int x0 = std::max(0, static_cast<int>(c.x() - r1)), x1 = std::min(f.cols - 1, static_cast<int>(c.x() + r1));
  const int y0 = std::max(0, static_cast<int>(c.y() - r1)), y1 = std::min(f.rows - 1, static_cast<int>(c.y() + r1));
  for (int y = y0; y <= y1; y += step)
    for (int x = x0; x <= x1; x += step) {
      const double d = std::hypot(x - c.x(), y - c.y());
      if (d >= r0 && d < r1) v.push_back(f.at<float>(y, x));
    }
  if (v.empty()) return std::nan("");
  const auto k = static_cast<size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

std::optional<double> edge_on_ray(const cv::Mat& smooth, const Vec2& c, const Vec2& dir, double from,
                                  double to, double min_step, double glint_level) {
  constexpr double kStep = 0.5;
  const int n = static_cast<int>((to - from) / kStep) + 1;
  if (n < 5) return std::nullopt;
  std::array<float, 512> v{};
  if (n + 8 > static_cast<int>(v.size())) return std::nullopt;
  // 4 samples of margin at each end for the derivative and the step test.
  for (int i = 0; i < n + 8; ++i) {
    const Vec2 p = c + (from + (i - 4) * kStep) * dir;
    v[static_cast<size_t>(i)] = bilinear(smooth, p.x(), p.y());
    if (std::isnan(v[static_cast<size_t>(i)])) return std::nullopt;
  }
  int best = -1;
  float best_d = 0.0f;
  for (int i = 4; i < n + 4; ++i) {
    const float d = v[static_cast<size_t>(i + 1)] - v[static_cast<size_t>(i - 1)];
    if (d > best_d) {
      best_d = d;
      best = i;
    }
  }
  if (best < 0) return std::nullopt;
  const auto s = [&](int i) { return v[static_cast<size_t>(std::clamp(i, 0, n + 7))]; };
  if (s(best + 4) - s(best - 4) < min_step) return std::nullopt;
  for (int i = best - 6; i <= best + 6; ++i)
    if (s(i) > glint_level) return std::nullopt;
  // Parabola through the derivative at best − 1, best, best + 1.
  const double dm = s(best) - s(best - 2), d0 = best_d, dp = s(best + 2) - s(best);
  const double denom = dm - 2.0 * d0 + dp;
  const double offset = denom < 0.0 ? std::clamp(0.5 * (dm - dp) / denom, -0.5, 0.5) : 0.0;
  return from + (best - 4 + offset) * kStep;
}

std::optional<double> first_rise(const cv::Mat& smooth, const Vec2& c, const Vec2& dir, double max_rho,
                                 double level, double glint_level) {
  constexpr double kStep = 0.5;
  int above = 0;
  bool glint = false;
  for (double rho = 1.0; rho <= max_rho; rho += kStep) {
    const Vec2 p = c + rho * dir;
    const float v = bilinear(smooth, p.x(), p.y());
    if (std::isnan(v)) return std::nullopt;
    if (v > glint_level) {
      glint = true;
      above = 0;
      continue;
    }
    if (v > level) {
      if (++above == 3) return glint && rho < max_rho ? std::optional<double>() : rho - 2 * kStep;
    } else {
      above = 0;
      glint = false;
    }
  }
  return std::nullopt;
}

std::vector<Vec2> edges_across(const cv::Mat& smooth, const Ellipse& e, int rays, double band_px, double min_step,
                               double glint_level) {
  const double cs = std::cos(e.angle), sn = std::sin(e.angle);
  std::vector<Vec2> points;
  for (int k = 0; k < rays; ++k) {
    const double t = 2.0 * kPi * k / rays;
    const Vec2 dir(std::cos(t), std::sin(t));
    // The ellipse's radius along dir.
    const double u = (cs * dir.x() + sn * dir.y()) / e.semi_major, v = (-sn * dir.x() + cs * dir.y()) / e.semi_minor;
    const double rho = 1.0 / std::sqrt(u * u + v * v);
    if (const std::optional<double> at =
            edge_on_ray(smooth, e.center, dir, std::max(0.5, rho - band_px), rho + band_px, min_step, glint_level))
      points.push_back(e.center + *at * dir);
  }
  return points;
}

double angular_coverage(const std::vector<Vec2>& points, const Vec2& center, int sectors) {
  std::vector<bool> hit(static_cast<size_t>(sectors), false);
  for (const Vec2& p : points) {
    const double a = std::atan2(p.y() - center.y(), p.x() - center.x());
    const int k = static_cast<int>((a + kPi) / (2.0 * kPi) * sectors);
    hit[static_cast<size_t>(std::clamp(k, 0, sectors - 1))] = true;
  }
  return static_cast<double>(std::count(hit.begin(), hit.end(), true)) / sectors;
}

Outline outline_evidence(const cv::Mat& smooth, const Ellipse& e, double pupil, double surround) {
  constexpr int kPoints = 64;
  const double gap = 1.5 + 0.08 * e.semi_minor;
  const double glint_level = glint_threshold(surround);
  std::vector<float> step, inside;
  for (int k = 0; k < kPoints; ++k) {
    const Vec2 p = e.point_at(2.0 * kPi * k / kPoints);
    const Vec2 d = (p - e.center).normalized();
    const float in = bilinear(smooth, p.x() - gap * d.x(), p.y() - gap * d.y());
    const float on = bilinear(smooth, p.x(), p.y());
    const float out = bilinear(smooth, p.x() + gap * d.x(), p.y() + gap * d.y());
    if (std::max({in, on, out}) > glint_level) continue;  // false for NaN
    inside.push_back(in);
    step.push_back(std::isnan(out - in) ? -1.0f : out - in);  // off the frame: no support
  }
  Outline out;
  if (step.size() < kPoints / 2) return out;
  // The outline's typical step is the upper quartile of the steps (a lid may hide half of it).
  std::vector<float> sorted = step;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(3 * sorted.size() / 4), sorted.end());
  const double typical = sorted[3 * sorted.size() / 4];
  const double need = std::max({0.02, 0.35 * typical, 0.15 * (surround - pupil)});
  const double dark = pupil + 0.5 * (surround - pupil);
  const double w = 1.0 / static_cast<double>(step.size());
  for (size_t k = 0; k < step.size(); ++k) {
    if (step[k] >= need)
      out.supported += w;
    else if (inside[k] >= dark)
      out.covered += w;
  }
  return out;
}

}  // namespace hmd::tracking::detail
