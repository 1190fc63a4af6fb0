// Eye-camera frames and the lens mask M_L as OpenCV images. Pixel centres at integers.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "hmd/tracking/ellipse_fit.hpp"

namespace hmd::tracking {

/// A frame (8/16-bit PNG or any image OpenImageIO reads; colour becomes its Rec. 601 luma) as
/// CV_32FC1 in [0, 1]: stored value over full scale. Throws InputError naming the file when it is
/// unreadable, empty, has more than four channels or a pixel that is not a finite number.
cv::Mat load_eye_image(const std::string& path);

/// A lens-mask file (grey or colour, nonzero luma = lens) as CV_8UC1 0/255. Throws InputError naming the
/// file when it cannot be read, has no lens pixel, or is not `expected` in size.
cv::Mat load_lens_mask(const std::string& path, cv::Size expected);

/// M_L from a calibration frame in which the lens shows lit (the eye or a white target behind it):
/// pixels above 10 % of the frame's 99th percentile, closed over 15 px, the largest region with its
/// holes filled, eroded by `margin_px` so the vignetted rim stays out. Empty when nothing is lit.
cv::Mat lens_mask_from_image(const cv::Mat& frame, int margin_px = 3);

/// The centroid (px) of the mask's nonzero pixels: the default p_E of Alg. 5. A caller tracking many
/// frames against one mask computes it once (it costs as much as a third of a frame's tracking).
/// Throws InputError when the mask is empty.
Vec2 lens_mask_centroid(const cv::Mat& mask);

/// The gain normalisation the trackers apply: scales the frame so that the 99th percentile of the
/// pixels inside `mask` (the brightest skin and sclera) becomes kReferenceLevel, and clamps to
/// [0, 1]. The paper's absolute thresholds (t_visibility 0.4, t_G 0.9, the 0.4–0.7 tonal band) then
/// hold at any exposure, glints (saturated, far above the skin) stay above t_G and the skin below
/// it. Black stays black.
inline constexpr double kReferenceLevel = 0.75;
cv::Mat normalise_exposure(const cv::Mat& frame, const cv::Mat& mask);

}  // namespace hmd::tracking
