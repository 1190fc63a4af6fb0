// The hybrid detector's coarse search for dark, round regions (after Pupil Labs' detector): a
// centre-surround contrast on an integral image over a range of sizes.
#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "hybrid.hpp"

namespace hmd::tracking::detail {
namespace {

/// The mean of the box [x0, x1) × [y0, y1) (clipped to the image) of an integral image, and its area.
std::pair<double, double> box_mean(const cv::Mat& integral, int x0, int y0, int x1, int y1) {
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, integral.cols - 1);
  y1 = std::min(y1, integral.rows - 1);
  if (x1 <= x0 || y1 <= y0) return {0.0, 0.0};
  const double s = integral.at<double>(y1, x1) - integral.at<double>(y0, x1) - integral.at<double>(y1, x0) +
                   integral.at<double>(y0, x0);
  const double area = static_cast<double>(x1 - x0) * (y1 - y0);
  return {s / area, area};
}

/// The coarse search. The frame is reduced by an integer factor to a smaller side of about 100 px;
/// at each radius (a geometric series over the plausible pupil sizes, steps of 15 %) a square of the
/// pupil's area is compared with the ring round it out to twice its half-size, on a grid of a third
/// of the radius; at least half the ring must lie in the frame. The strongest responses come back,
/// none within the half-size of a stronger one of a similar size (a factor 1.5), so that a pupil
/// inside a dark iris or shadow is still proposed beside them.
}  // namespace

std::vector<Candidate> dark_candidates(const cv::Mat& frame, const HybridOptions& o) {
  const int min_side = std::min(frame.cols, frame.rows);
  const int factor = std::max(1, static_cast<int>(std::lround(min_side / 100.0)));
  cv::Mat small;
  if (factor > 1)
    cv::resize(frame, small, cv::Size(frame.cols / factor, frame.rows / factor), 0, 0, cv::INTER_AREA);
  else
    small = frame.clone();
  // A grey closing removes dark lines thinner than 3 small pixels (lashes, a lid's margin), so
  // that what is left dark is a blob.
  cv::morphologyEx(small, small, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  cv::Mat integral;
  cv::integral(small, integral, CV_64F);
  const double side = std::min(small.cols, small.rows);
  struct Response {
    int x, y, half;
    double contrast;
  };
  std::vector<Response> responses;
  std::vector<float> grid;
  for (double r = std::max(1.2, 0.5 * o.min_pupil_diameter * side); r <= 0.5 * o.max_pupil_diameter * side;
       r *= 1.25) {
    const int a = std::max(1, static_cast<int>(std::lround(0.886 * r)));  // the square of the disc's area
    const int step = std::max(1, static_cast<int>(std::lround(0.75 * a)));
    const double full_ring = 12.0 * a * a;
    const int nx = (small.cols + step - 1) / step, ny = (small.rows + step - 1) / step;
    grid.assign(static_cast<size_t>(nx) * ny, 0.0f);
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const int x = i * step, y = j * step;
        const auto [inner, inner_area] = box_mean(integral, x - a, y - a, x + a, y + a);
        const auto [outer, outer_area] = box_mean(integral, x - 2 * a, y - 2 * a, x + 2 * a, y + 2 * a);
        if (inner_area < 2.0 * a * a || outer_area - inner_area < 0.5 * full_ring) continue;
        const double ring = (outer * outer_area - inner * inner_area) / (outer_area - inner_area);
        grid[static_cast<size_t>(j) * nx + i] = static_cast<float>((ring - inner) / (ring + inner + 0.05));
      }
    // Only the grid's local maxima are proposed.
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const float v = grid[static_cast<size_t>(j) * nx + i];
        if (v <= o.min_candidate_contrast) continue;
        bool peak = true;
        for (int dj = -1; dj <= 1 && peak; ++dj)
          for (int di = -1; di <= 1 && peak; ++di) {
            const int ii = i + di, jj = j + dj;
            if ((di || dj) && ii >= 0 && jj >= 0 && ii < nx && jj < ny && grid[static_cast<size_t>(jj) * nx + ii] > v)
              peak = false;
          }
        if (peak) responses.push_back({i * step, j * step, a, v});
      }
  }
  std::sort(responses.begin(), responses.end(),
            [](const Response& p, const Response& q) { return p.contrast > q.contrast; });
  std::vector<Candidate> out;
  std::vector<Response> kept;
  for (const Response& r : responses) {
    if (static_cast<int>(kept.size()) >= o.candidates) break;
    const bool near = std::any_of(kept.begin(), kept.end(), [&](const Response& k) {
      const double ratio = static_cast<double>(std::max(k.half, r.half)) / std::min(k.half, r.half);
      return ratio < 1.5 && std::hypot(k.x - r.x, k.y - r.y) < std::max(k.half, r.half);
    });
    if (near) continue;
    kept.push_back(r);
    // Back to frame pixels: small pixel x covers frame pixels x f … x f + f − 1.
    const double f = factor, shift = 0.5 * (f - 1.0);
    out.push_back({Vec2(r.x * f + shift, r.y * f + shift), r.half / 0.886 * f, r.contrast});
  }
  return out;
}

}  // namespace hmd::tracking::detail
