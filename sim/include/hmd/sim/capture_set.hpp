// Calibration capture sets: a directory of images with a manifest, capture.json ("format":
// "hmdsim.capture/1", docs/calibration.md) naming the step, the target and the images, and, for
// sets the simulator made, the truth (kept for comparison; the solvers never read it).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmd/sim/scene.hpp"
#include "hmd/sim/target_capture.hpp"

namespace hmd::sim {

inline constexpr const char* kCaptureFormat = "hmdsim.capture/1";

struct CaptureManifest {
  std::string file;  ///< the manifest's path
  std::string step;  ///< "camera"
  PlanarTarget target;
  std::vector<std::string> images;  ///< paths, resolved against the manifest's directory
  nlohmann::json truth;             ///< null when the set does not come from the simulator
};

/// Reads DIR/capture.json (or the manifest file given), validating every field; throws InputError
/// naming the file, line and field.
CaptureManifest read_capture_manifest(const std::string& dir_or_file);

/// A target as the manifest stores it ({"pattern", "grid", "pitch_mm", "circle_radius_mm"}).
nlohmann::json target_json(const PlanarTarget& target);
/// The camera's intrinsics and distortion as the scene format writes them (docs/scene-format.md).
nlohmann::json camera_json(const optics::Camera& camera);
/// A pose as {"rotation": 3 rows, "translation_mm"}.
nlohmann::json pose_json(const Pose& pose);

/// Renders the camera-intrinsics set: `views` poses of `target` (calibration_views) in front of the
/// scene's eye camera, written as DIR/view_NN.png, then capture.json with the truth. Each file is
/// written atomically and the manifest last, so a set without one is incomplete. Calls `progress`
/// with (done, total) after each image.
CaptureManifest write_camera_captures(const Scene& scene, const PlanarTarget& target, int views,
                                      std::uint64_t seed, const std::string& dir,
                                      const std::function<void(int, int)>& progress = {});

}  // namespace hmd::sim
