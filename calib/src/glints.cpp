#include "hmd/calib/glints.hpp"

#include <algorithm>

#include <opencv2/imgproc.hpp>

namespace hmd::calib {

std::vector<Glint> detect_glints(const cv::Mat& frame, const cv::Mat& mask, const GlintOptions& options) {
  cv::Mat bright = (frame > options.threshold) & (mask > 0);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(bright, labels, stats, centroids, 8, CV_32S);
  std::vector<Glint> glints;
  for (int i = 1; i < n; ++i) {
    if (stats.at<int>(i, cv::CC_STAT_AREA) > options.max_area_px) continue;
    // Sub-pixel centroid over the component's box grown by 2 px (the glint's flanks below the
    // threshold count too), weighted by the excess over the box border's mean.
    const cv::Rect box =
        cv::Rect(stats.at<int>(i, cv::CC_STAT_LEFT) - 2, stats.at<int>(i, cv::CC_STAT_TOP) - 2,
                 stats.at<int>(i, cv::CC_STAT_WIDTH) + 4, stats.at<int>(i, cv::CC_STAT_HEIGHT) + 4) &
        cv::Rect(0, 0, frame.cols, frame.rows);
    double border = 0.0;
    int border_n = 0;
    for (int y = box.y; y < box.y + box.height; ++y)
      for (int x = box.x; x < box.x + box.width; ++x)
        if (y == box.y || x == box.x || y == box.y + box.height - 1 || x == box.x + box.width - 1) {
          border += frame.at<float>(y, x);
          ++border_n;
        }
    border /= border_n;
    Glint g;
    g.area_px = stats.at<int>(i, cv::CC_STAT_AREA);
    double weight = 0.0;
    for (int y = box.y; y < box.y + box.height; ++y)
      for (int x = box.x; x < box.x + box.width; ++x) {
        const double v = frame.at<float>(y, x);
        g.peak = std::max(g.peak, v);
        const double wt = std::max(0.0, v - border);
        g.center_px += wt * Vec2(x, y);
        weight += wt;
      }
    g.center_px /= weight;
    glints.push_back(g);
  }
  std::sort(glints.begin(), glints.end(),
            [](const Glint& a, const Glint& b) { return a.center_px.x() < b.center_px.x(); });
  return glints;
}

std::optional<Ellipse> glint_ring_ellipse(const std::vector<Glint>& glints) {
  std::vector<Vec2> centres;
  for (const Glint& g : glints) centres.push_back(g.center_px);
  RansacOptions ransac;
  ransac.inlier_px = 1.5;
  ransac.min_inlier_fraction = 0.0;
  const EllipseFit fit = fit_ellipse_ransac(centres, ransac);
  return fit.inliers >= 5 ? fit.ellipse : std::nullopt;
}

}  // namespace hmd::calib
