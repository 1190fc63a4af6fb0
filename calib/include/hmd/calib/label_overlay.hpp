// A rendered frame's exact labels drawn on it, for people to check a render against its labels.
#pragma once

#include <opencv2/core.hpp>

#include "hmd/sim/labels.hpp"

namespace hmd::calib {

/// The frame (CV_32FC1 [0, 1]) as 8-bit RGB with its exact labels drawn on it: the apparent pupil
/// ellipse and the image of the pupil centre in green, the edge points in yellow (red where hidden),
/// the visible glints in cyan.
cv::Mat draw_labels(const cv::Mat& frame, const sim::Labels& labels);

}  // namespace hmd::calib
