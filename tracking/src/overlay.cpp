#include "hmd/tracking/overlay.hpp"

#include <cmath>
#include <numbers>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "hmd/core/check.hpp"
#include "hmd/core/image_io.hpp"

namespace hmd::tracking {

cv::Point fixed_point(const Vec2& p) {
  return cv::Point(static_cast<int>(std::lround(p.x() * 16)), static_cast<int>(std::lround(p.y() * 16)));
}
void draw_ellipse(cv::Mat& rgb, const Ellipse& e, const cv::Scalar& colour) {
  cv::ellipse(rgb, fixed_point(e.center),
              cv::Size(static_cast<int>(std::lround(e.semi_major * 16)),
                       static_cast<int>(std::lround(e.semi_minor * 16))),
              e.angle * 180.0 / std::numbers::pi, 0.0, 360.0, colour, 1, cv::LINE_AA, kShift);
}
void draw_cross(cv::Mat& rgb, const Vec2& p, const cv::Scalar& colour, int marker, int size) {
  cv::drawMarker(rgb, cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y()))),
                 colour, marker, size, 1);
}
cv::Mat rgb_of(const cv::Mat& frame) {
  cv::Mat grey, rgb;
  frame.convertTo(grey, CV_8UC1, 255.0);
  cv::cvtColor(grey, rgb, cv::COLOR_GRAY2RGB);
  return rgb;
}


void write_png(const std::string& path, const cv::Mat& image) {
  HMD_CHECK(image.type() == CV_8UC3 || image.type() == CV_8UC1, "write_png: an 8-bit grey or RGB image");
  const cv::Mat c = image.isContinuous() ? image : image.clone();
  const std::vector<std::uint8_t> bytes(c.datastart, c.dataend);
  if (image.type() == CV_8UC3)
    core::write_png_rgb8(path, image.cols, image.rows, bytes);
  else
    core::write_png8(path, image.cols, image.rows, bytes);
}

cv::Mat draw_overlay(const cv::Mat& frame, const PupilResult& r) {
  cv::Mat rgb = rgb_of(frame);
  if (r.glint_ring) draw_ellipse(rgb, *r.glint_ring, kCyan);
  for (const Glint& g : r.glints)
    cv::circle(rgb, fixed_point(g.center_px), 3 * 16, kGreen, 1, cv::LINE_AA, kShift);
  if (r.approximate_px) draw_cross(rgb, *r.approximate_px, kYellow, cv::MARKER_TILTED_CROSS, 9);
  if (r.ellipse) {
    draw_ellipse(rgb, *r.ellipse, kRed);
    draw_cross(rgb, r.ellipse->center, kRed, cv::MARKER_CROSS, 11);
  }
  std::string text = to_string(r.state);
  if (r.ellipse) text += "  confidence " + std::to_string(r.confidence).substr(0, 4);
  cv::putText(rgb, text, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, kYellow, 1, cv::LINE_AA);
  return rgb;
}

}  // namespace hmd::tracking
