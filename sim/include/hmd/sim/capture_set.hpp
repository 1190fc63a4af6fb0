// Calibration capture sets: a directory of images with a manifest, capture.json ("format":
// "hmdsim.capture/1", docs/calibration.md) naming the step, the target and the images, and, for
// sets the simulator made, the truth (kept for comparison; the solvers never read it). Also the
// readers of the calibration steps' output files that later steps take as input.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmd/sim/ior_bench.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/sim/geometry_json.hpp"
#include "hmd/sim/scene.hpp"
#include "hmd/sim/sensor.hpp"
#include "hmd/sim/target_capture.hpp"

namespace hmd::sim {

inline constexpr const char* kCaptureFormat = "hmdsim.capture/1";

struct CaptureManifest {
  std::string file;  ///< the manifest's path
  std::string step;  ///< "camera", "camera-pose", "mirror", "ior", "lens-holder", "eye" or "gaze"
  PlanarTarget target;
  /// Where the target is fixed, known from the CAD model (not a calibration unknown): for camera-pose
  /// hmd_from_target (the pattern on the display), for mirror mirror_from_target (on the mirror's
  /// coated face); identity for the camera step.
  Pose target_placement = Pose::Identity();
  /// The IOR bench (step "ior"): its wavelength (nm), camera-to-lens distance and ring edges (mm),
  /// and each image's pattern distance (mm, from the lens's last vertex).
  double wavelength_nm = 0.0, camera_distance = 0.0;
  std::vector<double> ring_radii, pattern_distances;
  /// The eye set (step "eye"): each registration step's marker and features, and whether the loop
  /// converged (both optional: a real set may hold only the registered frame); its last image is
  /// the registered frame.
  nlohmann::json registration;
  bool converged = false;
  /// The user-calibration set (step "gaze"): each image's fixation target on the display (px,
  /// pixel centres at integers).
  std::vector<optics::Vec2> fixations_px;
  std::vector<std::string> images;  ///< paths, resolved against the manifest's directory
  nlohmann::json truth;             ///< null when the set does not come from the simulator
};

/// The most images a capture set names: 1000, far above any calibration step's needs (a camera
/// calibration takes 10 to 50 views) and a bound on what one small manifest makes a step read and fit.
inline constexpr std::size_t kMaxCaptureImages = 1000;

/// Reads DIR/capture.json (or the manifest file given), validating every field; throws InputError
/// naming the file, line and field.
CaptureManifest read_capture_manifest(const std::string& dir_or_file);

/// A target as the manifest stores it ({"pattern", "grid", "pitch_mm", "circle_radius_mm"}).
nlohmann::json target_json(const PlanarTarget& target);
/// Renders the camera-intrinsics set: `views` poses of `target` (calibration_views) in front of the
/// scene's eye camera, written as DIR/view_NN.png, then capture.json with the truth. Each file is
/// written atomically and the manifest last, so a set without one is incomplete. Calls `progress`
/// with (done, total) after each image.
CaptureManifest write_camera_captures(const Scene& scene, const PlanarTarget& target, int views,
                                      std::uint64_t seed, const std::string& dir,
                                      const std::function<void(int, int)>& progress = {});

/// Renders the camera-pose set (the target on the display, the mirror taken out) or the mirror set
/// (the target on the mirror's coated face): `frames` images of the one static view, each with its
/// own noise. The target is centred where the camera's axis meets that surface, its x along the
/// surface's x, printed side towards the camera. A pitch of 0 picks one so the board spans half the
/// image width (0.05 mm steps); a circle radius of 0 is 0.28 of the pitch. Throws InputError when the
/// board does not fit in the view.
CaptureManifest write_placed_target_captures(const Scene& scene, PlanarTarget target, const std::string& step,
                                             int frames, std::uint64_t seed, const std::string& dir);

/// Renders the lens-holder set (step 5): the headset as the eye camera sees it with only the ring
/// lights on (the LED ring and display off), `frames` images each with its own noise, at `spp`
/// samples per pixel. The exposure is set as an auto-exposure would: the 99.5th percentile of the
/// radiance at 75 % of full scale. The truth records hmd_from_lens. Throws InputError when the scene
/// has no ring lights. `progress` gets the render's (rows done, rows).
CaptureManifest write_lens_holder_captures(const Scene& scene, int frames, int spp, std::uint64_t seed,
                                           const std::string& dir, const std::function<void(int, int)>& progress = {});

/// Writes the eye set (step 6) of a registration run: frame k as DIR/step_NN.png, then the manifest
/// with `registration` (one object a step), `converged` and the truth.
CaptureManifest write_eye_captures(const Scene& scene, const std::vector<SensorImage>& frames,
                                   const nlohmann::json& registration, bool converged,
                                   const nlohmann::json& truth, std::uint64_t seed, const std::string& dir);

/// Writes the user-calibration set: frame k, the user fixating `targets_px[k]` on the display, as
/// DIR/fixation_NN.png, then the manifest with the targets and the truth.
CaptureManifest write_gaze_captures(const Scene& scene, const std::vector<SensorImage>& frames,
                                    const std::vector<optics::Vec2>& targets_px, const nlohmann::json& truth,
                                    std::uint64_t seed, const std::string& dir);

/// Renders the IOR set at `wavelength_nm`: the scene's lens (its own medium: the truth) on the bench
/// with the scene's eye camera `camera_distance` mm before it, one image per pattern distance
/// (IorBench's 50 mm bullseye). The truth records the lens's IOR at that wavelength.
CaptureManifest write_ior_captures(const Scene& scene, double wavelength_nm,
                                   const std::vector<double>& distances, double camera_distance,
                                   std::uint64_t seed, const std::string& dir);

}  // namespace hmd::sim
