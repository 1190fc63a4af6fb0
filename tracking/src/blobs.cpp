#include "blobs.hpp"

#include <algorithm>

#include <opencv2/imgproc.hpp>

namespace hmd::tracking::detail {

std::vector<Blob> find_blobs(const cv::Mat& binary, int min_pixels) {
  cv::Mat labels;
  const int n = cv::connectedComponents(binary, labels, 8, CV_32S);
  std::vector<Blob> all(static_cast<size_t>(std::max(n - 1, 0)));
  for (int y = 0; y < labels.rows; ++y) {
    const int* row = labels.ptr<int>(y);
    for (int x = 0; x < labels.cols; ++x)
      if (row[x] > 0) all[row[x] - 1].pixels.emplace_back(x, y);
  }
  std::vector<Blob> blobs;
  for (Blob& b : all) {
    if (static_cast<int>(b.pixels.size()) < min_pixels) continue;
    cv::convexHull(b.pixels, b.hull);
    b.hull_area = cv::contourArea(b.hull);
    cv::Point2d sum(0, 0);
    for (const cv::Point& p : b.pixels) sum += cv::Point2d(p.x, p.y);
    b.centroid = sum / static_cast<double>(b.pixels.size());
    b.box = cv::boundingRect(b.pixels);
    blobs.push_back(std::move(b));
  }
  return blobs;
}

std::vector<cv::Point> largest_with_merge(const std::vector<Blob>& blobs, double hull_fraction,
                                          double min_solidity) {
  if (blobs.empty()) return {};
  const auto solid = [&](const Blob& b) {
    return static_cast<double>(b.pixels.size()) >= min_solidity * b.hull_area;
  };
  const bool any_solid = std::any_of(blobs.begin(), blobs.end(), solid);
  const auto largest = std::max_element(blobs.begin(), blobs.end(), [&](const Blob& a, const Blob& b) {
    const bool sa = !any_solid || solid(a), sb = !any_solid || solid(b);
    return sa != sb ? sb : a.hull_area < b.hull_area;
  });
  double total = 0.0;
  for (const Blob& b : blobs) total += b.hull_area;
  std::vector<cv::Point> pixels = largest->pixels;
  if (largest->hull_area < hull_fraction * total) {
    const double reach = 0.5 * std::max(largest->box.width, largest->box.height);
    for (const Blob& b : blobs)
      if (&b != &*largest && (!any_solid || solid(b)) && cv::norm(b.centroid - largest->centroid) < reach)
        pixels.insert(pixels.end(), b.pixels.begin(), b.pixels.end());
  }
  return pixels;
}

cv::Mat region_of(const std::vector<cv::Point>& pixels, cv::Size size) {
  cv::Mat region = cv::Mat::zeros(size, CV_8UC1);
  for (const cv::Point& p : pixels) region.at<std::uint8_t>(p) = 255;
  return region;
}

std::vector<Vec2> outer_contour(const cv::Mat& region) {
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(region.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  std::vector<Vec2> out;
  if (contours.empty()) return out;
  const auto longest = std::max_element(contours.begin(), contours.end(),
                                        [](const auto& a, const auto& b) { return a.size() < b.size(); });
  for (const cv::Point& p : *longest) out.emplace_back(p.x, p.y);
  return out;
}

}  // namespace hmd::tracking::detail
