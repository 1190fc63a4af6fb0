// Sub-pixel sampling of float images, shared by the edge measurements of the calibration steps.
#pragma once

#include <cmath>

#include <opencv2/core.hpp>

namespace hmd::tracking {

/// Bilinear interpolation of a CV_32FC1 image at (x, y) px (pixel centres at integers); NaN where the
/// 2×2 neighbourhood leaves the image.
inline float bilinear(const cv::Mat& img, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= img.cols || y0 + 1 >= img.rows) return std::nanf("");
  const double fx = x - x0, fy = y - y0;
  const float* r0 = img.ptr<float>(y0);
  const float* r1 = img.ptr<float>(y0 + 1);
  return static_cast<float>((1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) +
                            fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]));
}

}  // namespace hmd::tracking
