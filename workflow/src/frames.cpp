#include "frames.hpp"

#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "hmd/calib/camera_calibration.hpp"
#include "hmd/core/error.hpp"
#include "hmd/tracking/eye_image.hpp"
#include "hmd/tracking/overlay.hpp"

namespace hmd::workflow::detail {

namespace fs = std::filesystem;

Detections detect_in_images(const std::vector<std::string>& images, const sim::PlanarTarget& target,
                            std::optional<cv::Size> expected) {
  Detections d;
  for (const std::string& path : images) {
    const cv::Mat frame = tracking::load_eye_image(path);
    if (d.size.width == 0) d.size = expected.value_or(frame.size());
    if (frame.size() != d.size)
      throw InputError(path + ": " + std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
                       " px, but " + (expected ? "the calibrated camera's" : "the first image's") +
                       " resolution is " + std::to_string(d.size.width) + "x" +
                       std::to_string(d.size.height));
    cv::Mat grey;
    frame.convertTo(grey, CV_8U, 255.0);
    if (std::optional<std::vector<optics::Vec2>> found = calib::detect_target(grey, target)) {
      d.views.push_back(std::move(*found));
      d.used.push_back(path);
    } else {
      d.rejected.push_back(
          {{"image", path}, {"reason", "the whole " + target.describe() + " was not found"}});
    }
  }
  return d;
}

void draw_view(const std::string& image, const std::vector<optics::Vec2>& found,
               const std::vector<optics::Vec2>& fitted, const std::string& path) {
  cv::Mat grey, rgb;
  tracking::load_eye_image(image).convertTo(grey, CV_8U, 255.0);
  cv::cvtColor(grey, rgb, cv::COLOR_GRAY2RGB);
  for (size_t k = 0; k < found.size(); ++k) {
    cv::circle(rgb, cv::Point2d(found[k].x(), found[k].y()), 4, {0, 255, 0}, 1, cv::LINE_AA);
    const cv::Point2d q(fitted[k].x(), fitted[k].y());
    cv::line(rgb, q - cv::Point2d(3, 0), q + cv::Point2d(3, 0), {255, 0, 0}, 1, cv::LINE_AA);
    cv::line(rgb, q - cv::Point2d(0, 3), q + cv::Point2d(0, 3), {255, 0, 0}, 1, cv::LINE_AA);
  }
  tracking::write_png(path, rgb);
}

cv::Mat load_frame_for(const std::string& path, const optics::Camera& camera, const std::string& camera_is) {
  const cv::Mat frame = tracking::load_eye_image(path);
  if (frame.cols != camera.width || frame.rows != camera.height)
    throw InputError(path + ": " + std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
                     " px, but " + camera_is + " " + std::to_string(camera.width) + "x" +
                     std::to_string(camera.height));
  return frame;
}

namespace {

/// "an eye", "a gaze": the steps' names that start with a vowel take "an".
std::string with_article(const std::string& step) {
  return (step == "ior" || step == "eye" ? "an " : "a ") + step;
}

}  // namespace

sim::CaptureManifest read_set(const std::string& dir, const std::string& step) {
  const sim::CaptureManifest m = sim::read_capture_manifest(dir);
  if (m.step != step)
    throw InputError(m.file + ": /step: " + with_article(m.step) + " set, not " + with_article(step) + " set");
  return m;
}

std::string overlay_path(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / fs::path(name).filename()).string();
}

}  // namespace hmd::workflow::detail
