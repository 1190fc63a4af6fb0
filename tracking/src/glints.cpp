#include "hmd/tracking/glints.hpp"

#include <algorithm>
#include <limits>

#include <opencv2/imgproc.hpp>

namespace hmd::tracking {

std::vector<Glint> detect_glints(const cv::Mat& frame, const cv::Mat& mask, const GlintOptions& options) {
  cv::Mat bright = (frame > options.threshold) & mask;
  // Each component's area and box from the labels. (OpenCV 4.6's connectedComponentsWithStats
  // takes about 13 times as long as the labelling alone on a sparse frame.)
  cv::Mat labels;
  const int n = cv::connectedComponents(bright, labels, 8, CV_32S);
  struct Component {
    int area = 0, x0 = std::numeric_limits<int>::max(), y0 = std::numeric_limits<int>::max(), x1 = -1,
        y1 = -1;
  };
  std::vector<Component> components(static_cast<size_t>(std::max(n, 1)));
  for (int y = 0; y < labels.rows; ++y) {
    const int* row = labels.ptr<int>(y);
    for (int x = 0; x < labels.cols; ++x)
      if (row[x] > 0) {
        Component& c = components[static_cast<size_t>(row[x])];
        ++c.area;
        c.x0 = std::min(c.x0, x);
        c.x1 = std::max(c.x1, x);
        c.y0 = std::min(c.y0, y);
        c.y1 = std::max(c.y1, y);
      }
  }
  std::vector<Glint> glints;
  for (int i = 1; i < n; ++i) {
    const Component& c = components[static_cast<size_t>(i)];
    if (c.area > options.max_area_px) continue;
    // Sub-pixel centroid over the component's box grown by 2 px (the glint's flanks below the
    // threshold count too), weighted by the excess over the box border's mean.
    const cv::Rect box = cv::Rect(c.x0 - 2, c.y0 - 2, c.x1 - c.x0 + 5, c.y1 - c.y0 + 5) &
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
    g.area_px = c.area;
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

cv::Mat remove_glints(const cv::Mat& frame, const cv::Mat& mask, double threshold, int dilate_px) {
  cv::Mat glints = (frame > threshold) & mask;
  if (cv::countNonZero(glints) == 0) return frame.clone();
  if (dilate_px > 0)
    cv::dilate(glints, glints,
               cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * dilate_px + 1, 2 * dilate_px + 1}));
  // Normalised convolution: each glint pixel takes the mean of the other pixels in the 15 × 15 box
  // round it; the few with none there are filled from the filled ones on the next pass.
  cv::Mat out = frame.clone(), weight, sum, count;
  for (int pass = 0; pass < 8 && cv::countNonZero(glints) > 0; ++pass) {
    cv::Mat(glints == 0).convertTo(weight, CV_32F, 1.0 / 255.0);
    cv::boxFilter(out.mul(weight), sum, CV_32F, {15, 15}, {-1, -1}, false, cv::BORDER_REPLICATE);
    cv::boxFilter(weight, count, CV_32F, {15, 15}, {-1, -1}, false, cv::BORDER_REPLICATE);
    const cv::Mat fill = glints & (count > 0.5);
    cv::Mat mean = sum / cv::max(count, 1.0f);
    mean.copyTo(out, fill);
    glints &= ~fill;
  }
  return out;
}

}  // namespace hmd::tracking
