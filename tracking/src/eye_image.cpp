#include "hmd/tracking/eye_image.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "hmd/core/error.hpp"
#include "hmd/core/image_io.hpp"

namespace hmd::tracking {
namespace {

cv::Mat to_mat(const core::GreyImage& image) {
  cv::Mat m(image.height, image.width, CV_32FC1);
  std::copy(image.pixels.begin(), image.pixels.end(), m.ptr<float>());
  return m;
}

/// The q-quantile (0 … 1) of the frame's values (in [0, 1]) inside the mask, to 1/4096: from a
/// histogram of a grid of about 10⁴ pixels (every second pixel of every second row at least), ample
/// for a percentile. 0 for an empty mask.
float quantile_in(const cv::Mat& frame, const cv::Mat& mask, double q) {
  constexpr int kBins = 4096;
  std::vector<int> h(kBins + 1, 0);  // the last slot takes masked-out pixels
  const int step = std::max(2, static_cast<int>(std::sqrt(static_cast<double>(frame.total()) / 1e4)));
  for (int y = 0; y < frame.rows; y += step) {
    const float* f = frame.ptr<float>(y);
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < frame.cols; x += step)
      ++h[m[x] ? static_cast<size_t>(std::clamp(f[x] * static_cast<float>(kBins), 0.0f, kBins - 1.0f))
               : kBins];
  }
  long n = 0;
  for (int i = 0; i < kBins; ++i) n += h[i];
  if (n == 0) return 0.0f;
  const auto rank = static_cast<long>(q * static_cast<double>(n - 1));
  long seen = 0;
  for (int i = 0; i < kBins; ++i) {
    seen += h[i];
    if (seen > rank) return static_cast<float>((i + 0.5) / kBins);
  }
  return 1.0f;
}

}  // namespace

cv::Mat load_eye_image(const std::string& path) {
  const core::GreyImage image = core::read_grey_image(path, core::ColourInput::kToLuma);
  cv::Mat m = to_mat(image);
  if (image.full_scale != 1.0) m *= 1.0 / image.full_scale;
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x)
      if (!std::isfinite(m.at<float>(y, x)))
        throw InputError(path + ": pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                         ") is not a finite number");
  return cv::min(cv::max(m, 0.0), 1.0);
}

cv::Mat load_lens_mask(const std::string& path, cv::Size expected) {
  const core::GreyImage image = core::read_grey_image(path, core::ColourInput::kToLuma);
  if (image.width != expected.width || image.height != expected.height)
    throw InputError(path + ": the lens mask is " + std::to_string(image.width) + "x" +
                     std::to_string(image.height) + " px but the frames are " +
                     std::to_string(expected.width) + "x" + std::to_string(expected.height));
  cv::Mat mask = to_mat(image) > 0.0f;
  if (cv::countNonZero(mask) == 0) throw InputError(path + ": the lens mask has no lens pixel (all zero)");
  return mask;
}

cv::Mat lens_mask_from_image(const cv::Mat& frame, int margin_px) {
  const cv::Mat all(frame.size(), CV_8UC1, cv::Scalar(255));
  const float lit = 0.1f * quantile_in(frame, all, 0.99);
  if (lit <= 0.0f) return cv::Mat::zeros(frame.size(), CV_8UC1);
  cv::Mat bright = frame > lit;
  cv::morphologyEx(bright, bright, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, {15, 15}));
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(bright, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  cv::Mat mask = cv::Mat::zeros(frame.size(), CV_8UC1);
  if (contours.empty()) return mask;
  const auto largest = std::max_element(contours.begin(), contours.end(), [](const auto& a, const auto& b) {
    return cv::contourArea(a) < cv::contourArea(b);
  });
  cv::drawContours(mask, contours, static_cast<int>(largest - contours.begin()), cv::Scalar(255), cv::FILLED);
  if (margin_px > 0)
    cv::erode(mask, mask,
              cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * margin_px + 1, 2 * margin_px + 1}));
  return mask;
}

Vec2 lens_mask_centroid(const cv::Mat& mask) {
  const cv::Moments m = cv::moments(mask, true);
  if (m.m00 <= 0.0) throw InputError("lens_mask_centroid: the lens mask is empty");
  return Vec2(m.m10 / m.m00, m.m01 / m.m00);
}

cv::Mat normalise_exposure(const cv::Mat& frame, const cv::Mat& mask) {
  const float top = quantile_in(frame, mask, 0.99);
  if (top <= 0.0f) return frame.clone();
  cv::Mat out = frame * (kReferenceLevel / top);
  return cv::min(out, 1.0);
}

}  // namespace hmd::tracking
