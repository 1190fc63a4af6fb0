// Connected components with their convex hulls, shared by the pupil detectors (internal header).
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "hmd/tracking/ellipse_fit.hpp"

namespace hmd::tracking::detail {

struct Blob {
  std::vector<cv::Point> pixels;
  std::vector<cv::Point> hull;  ///< convex hull of the pixel centres, counter-clockwise on screen
  double hull_area = 0.0;       ///< px²
  cv::Point2d centroid;
  cv::Rect box;
};

/// The 8-connected components of a binary CV_8UC1 image with at least `min_pixels` pixels.
std::vector<Blob> find_blobs(const cv::Mat& binary, int min_pixels = 1);

/// Alg. 4, lines 7–10: the blob with the largest hull among those whose pixels fill at least
/// `min_solidity` of their hull (all blobs when none does); when its hull covers less than
/// `hull_fraction` of all blobs' hull area, merged with every such solid blob whose centroid lies
/// within half its largest extent. Returns the pixels; empty without blobs.
std::vector<cv::Point> largest_with_merge(const std::vector<Blob>& blobs, double hull_fraction,
                                          double min_solidity);

/// A CV_8UC1 image of `size`, 255 at the given pixels.
cv::Mat region_of(const std::vector<cv::Point>& pixels, cv::Size size);

/// The pixel centres of a CV_8UC1 region's longest outer contour (its holes ignored).
std::vector<Vec2> outer_contour(const cv::Mat& region);

}  // namespace hmd::tracking::detail
