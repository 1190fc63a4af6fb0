#include "hmd/calib/label_overlay.hpp"

#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "hmd/tracking/overlay.hpp"

namespace hmd::calib {

using namespace tracking;

cv::Mat draw_labels(const cv::Mat& frame, const sim::Labels& labels) {
  cv::Mat rgb = rgb_of(frame);
  for (std::size_t k = 0; k < labels.pupil_edge_px.size(); ++k)
    if (labels.pupil_edge_px[k])
      cv::circle(rgb, fixed_point(*labels.pupil_edge_px[k]), 16,
                 k < labels.pupil_edge_occluded.size() && labels.pupil_edge_occluded[k] ? kRed : kYellow, -1,
                 cv::LINE_AA, kShift);
  if (labels.pupil_ellipse) draw_ellipse(rgb, *labels.pupil_ellipse, kGreen);
  if (labels.pupil_center_px) draw_cross(rgb, *labels.pupil_center_px, kGreen, cv::MARKER_CROSS, 11);
  int glints = 0;
  for (const sim::GlintLabel& g : labels.glints)
    if (g.position_px && !g.occluded) {
      cv::circle(rgb, fixed_point(*g.position_px), 4 * 16, kCyan, 1, cv::LINE_AA, kShift);
      ++glints;
    }
  char text[96];
  std::snprintf(text, sizeof text, "labels: pupil %.2f mm, %d glints", 2.0 * labels.pupil_radius_mm, glints);
  cv::putText(rgb, text, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, kYellow, 1, cv::LINE_AA);
  return rgb;
}
}  // namespace hmd::calib
