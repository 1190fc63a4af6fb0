// Corneal glints in an eye-camera frame: threshold, connected components, sub-pixel centroids, and
// the ellipse through the glint ring.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "hmd/tracking/ellipse_fit.hpp"

namespace hmd::tracking {

struct Glint {
  Vec2 center_px = Vec2::Zero();  ///< centroid of the excess over the local background (2 px round)
  double area_px = 0.0;           ///< pixels above the threshold
  double peak = 0.0;              ///< the brightest value, [0, 1]
};

struct GlintOptions {
  double threshold = 0.9;  ///< t_G of Stengel et al. (normalised intensity)
  int max_area_px = 150;   ///< larger bright regions (skin highlights, the sclera) are not glints
};

/// Glints inside `mask` (CV_8UC1, 255 = search, 0 = not) of a normalised frame (CV_32FC1), sorted by x.
std::vector<Glint> detect_glints(const cv::Mat& frame, const cv::Mat& mask, const GlintOptions& options = {});

/// The ellipse through the glint ring: RANSAC over the centres (1.5 px), so that bright specks on the
/// skin are outliers; nullopt unless five or more glints lie on it.
std::optional<Ellipse> glint_ring_ellipse(const std::vector<Glint>& glints);

/// The frame with every glint inside the mask (above `threshold`, dilated by a disc of radius
/// `dilate_px`) inpainted by normalised convolution: the mean of the other pixels in the 15 × 15 box.
cv::Mat remove_glints(const cv::Mat& frame, const cv::Mat& mask, double threshold, int dilate_px);

}  // namespace hmd::tracking
