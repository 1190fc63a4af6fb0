// Drawing results on eye-camera frames for people to look at: sub-pixel primitives (coordinates in
// px, pixel centres at integers) and the tracker's overlay. RGB order, 8 bit.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "hmd/tracking/pupil.hpp"

namespace hmd::tracking {

inline const cv::Scalar kRed(255, 40, 40), kGreen(40, 255, 40), kCyan(40, 220, 255), kYellow(255, 230, 0);
/// Sub-pixel drawing: OpenCV's fixed-point coordinates carry this many fractional bits (1/16 px).
inline constexpr int kShift = 4;
/// `p` (px) in fixed point.
cv::Point fixed_point(const Vec2& p);
/// The ellipse's outline, 1 px wide, antialiased.
void draw_ellipse(cv::Mat& rgb, const Ellipse& e, const cv::Scalar& colour);
/// An OpenCV marker (cv::MARKER_*) of `size` px at the pixel nearest `p`.
void draw_cross(cv::Mat& rgb, const Vec2& p, const cv::Scalar& colour, int marker, int size);
/// A CV_32FC1 frame in [0, 1] as CV_8UC3.
cv::Mat rgb_of(const cv::Mat& frame);

/// Writes a CV_8UC3 (R first) or CV_8UC1 image as a PNG, atomically (core::write_png_rgb8 / write_png8).
void write_png(const std::string& path, const cv::Mat& image);

/// The frame (CV_32FC1 [0, 1]) as 8-bit RGB (CV_8UC3, R first) with the result drawn on it: the
/// pupil ellipse and centre in red, glints in green, the glint ring in cyan, p̃ in yellow, the state.
cv::Mat draw_overlay(const cv::Mat& frame, const PupilResult& result);

}  // namespace hmd::tracking
