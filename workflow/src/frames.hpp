// What the calibration steps share (internal header): capture frames read at a camera's size, the
// target found in each, and the found-versus-fitted overlays.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "hmd/optics/camera.hpp"
#include "hmd/sim/capture_set.hpp"
#include "hmd/sim/target_capture.hpp"

namespace hmd::workflow::detail {

/// The target's features in each image that shows all of it; the rest are listed with the reason.
struct Detections {
  std::vector<std::vector<optics::Vec2>> views;
  std::vector<std::string> used;  ///< the images of `views` (re-read to draw: a set may name thousands)
  nlohmann::json rejected = nlohmann::json::array();
  cv::Size size;
};
/// Throws InputError naming an image that cannot be read or differs from `expected` (or, without
/// it, from the first image) in size.
Detections detect_in_images(const std::vector<std::string>& images, const sim::PlanarTarget& target,
                            std::optional<cv::Size> expected = std::nullopt);

/// The frame at `image`, read again, with the found features (green circles) and the fitted ones
/// (red crosses), as an RGB PNG at `path`.
void draw_view(const std::string& image, const std::vector<optics::Vec2>& found,
               const std::vector<optics::Vec2>& fitted, const std::string& path);

/// A capture's frame (CV_32FC1 in [0, 1]), refused unless it has `camera`'s size; `camera_is` names
/// that camera in the message ("the headset's camera is").
cv::Mat load_frame_for(const std::string& path, const optics::Camera& camera, const std::string& camera_is);

/// The capture set at `dir`, refused unless it is of `step` ("camera-pose", "ior", …).
sim::CaptureManifest read_set(const std::string& dir, const std::string& step);

/// `name` (an overlay image) inside `dir`: dir/filename(name).
std::string overlay_path(const std::string& dir, const std::string& name);

}  // namespace hmd::workflow::detail
