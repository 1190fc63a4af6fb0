// The auto-threshold baseline of Table 2: a two-level Otsu threshold inside the lens, the largest
// dark blob with its holes filled, and the direct ellipse fit to its outer contour.
#include <opencv2/imgproc.hpp>

#include "blobs.hpp"
#include "pupil_methods.hpp"

namespace hmd::tracking::detail {
namespace {

/// Otsu's threshold of the values (in [0, 1], 256 bins); the largest-variance split.
double otsu(const std::vector<float>& values) {
  std::vector<double> h(256, 0.0);
  for (float v : values) h[std::clamp(static_cast<int>(v * 255.0f), 0, 255)] += 1.0;
  double total = 0.0, sum = 0.0;
  for (int i = 0; i < 256; ++i) {
    total += h[i];
    sum += i * h[i];
  }
  double w0 = 0.0, s0 = 0.0, best = -1.0;
  int split = 0;
  for (int i = 0; i < 256; ++i) {
    w0 += h[i];
    s0 += i * h[i];
    const double w1 = total - w0;
    if (w0 == 0.0 || w1 == 0.0) continue;
    const double m0 = s0 / w0, m1 = (sum - s0) / w1;
    const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
    if (between > best) {
      best = between;
      split = i;
    }
  }
  return (split + 1) / 255.0;
}

}  // namespace

PupilResult track_threshold(const cv::Mat& frame, const cv::Mat& mask) {
  PupilResult r;
  cv::Mat smooth;
  cv::GaussianBlur(frame, smooth, cv::Size(), 1.5);
  std::vector<float> values;
  for (int y = 0; y < smooth.rows; ++y)
    for (int x = 0; x < smooth.cols; ++x)
      if (mask.at<std::uint8_t>(y, x)) values.push_back(smooth.at<float>(y, x));
  // First split: eye and lashes from skin and sclera; second: the pupil from the rest of the dark.
  const double first = otsu(values);
  std::erase_if(values, [&](float v) { return v >= first; });
  if (values.empty()) {
    r.note = "the lens region has no dark part";
    return r;
  }
  const double t = otsu(values);
  const std::vector<Blob> blobs = find_blobs((smooth < t) & mask, 1);
  if (blobs.empty()) {
    r.note = "no pixel is below the automatic threshold";
    return r;
  }
  const Blob& largest = *std::max_element(blobs.begin(), blobs.end(), [](const Blob& a, const Blob& b) {
    return a.pixels.size() < b.pixels.size();
  });
  const EllipseFit fit = fit_ellipse_direct(outer_contour(region_of(largest.pixels, frame.size())));
  r.ellipse = fit.ellipse;
  r.state = EyeState::kVisible;
  if (!fit.ellipse) r.note = "the largest dark blob gives no ellipse: " + fit.problem;
  return r;
}

}  // namespace hmd::tracking::detail
