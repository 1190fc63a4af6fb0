// `hmdsim render`: one frame of the eye camera with its ground truth, written into a directory:
// image.png (sensor output), radiance.exr (noise-free radiance, W/(m²·sr)), mask.png (MaskClass per
// pixel), optionally mask_preview.png (each class in its colour) and labels.json (docs/labels.md).
// Every file is written atomically.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmd/sim/labels.hpp"
#include "hmd/sim/renderer.hpp"
#include "hmd/sim/sensor.hpp"

namespace hmd::sim {

struct RenderOutputs;

struct RenderJob {
  std::string output_dir = ".";
  RenderOptions options;
  bool write_exr = true;
  bool mask_preview = false;  ///< also mask_preview.png: each pixel in its class's mask_class_rgb
  /// labels.json names the scene's files relative to itself (core::record_paths_from_file); false
  /// keeps the names the scene gives (a dataset's, relative to its headset's folder).
  bool paths_from_labels = true;
  nlohmann::json annotations = nlohmann::json::object();  ///< members added to labels.json (e.g. "sample")
  /// Called after the frame's files and before labels.json is written, to write more files beside
  /// them (a layer above sim's pictures) and list them in the document's "files".
  std::function<void(RenderOutputs&)> more_files;
};

struct RenderOutputs {
  RenderResult render;
  SensorImage sensor;
  Labels labels;
  nlohmann::json document;  ///< labels.json
  std::vector<std::string> files;
};

/// The ground-truth state of the pupil for tracker evaluation, from the label ellipse and the mask:
/// the fraction of the ellipse's area the camera sees as pupil pixels. From kClosedBelow up:
/// "partially_occluded" below kVisibleFrom or when any labelled edge point is hidden, else "visible".
/// Below it the pupil is out of sight: "closed" when the eye itself (pupil, iris and sclera pixels)
/// covers less than kEyeOpenFrom of the ellipse's area, else "pupil_hidden" (a lid over the pupil of
/// an open eye). Null without a label ellipse (a pupil cut by the lens aperture).
inline constexpr double kClosedBelow = 0.1;
inline constexpr double kVisibleFrom = 0.9;
inline constexpr double kEyeOpenFrom = 0.5;
nlohmann::json pupil_visibility(const Labels& labels, const std::vector<std::uint8_t>& mask);

/// Motion blur: the sensor (a global shutter) integrates the radiance over its exposure while the
/// eye turns at the scene's yaw and pitch velocities. The exposure is cut into an odd number of
/// equal slices, each at most kSliceDeg of the eye's sweep (at most kMaxSlices), and the frame is
/// the mean of renders at the slices' mid-times (the midpoint rule); the middle slice is the
/// mid-exposure pose, whose mask and labels the frame keeps. The lids and lashes stay where the
/// mid-exposure gaze puts them (an approximation: docs/rendering.md).
inline constexpr double kSliceDeg = 0.25;
inline constexpr int kMaxSlices = 63;
int exposure_slices(const Scene& scene);
/// The frame's radiance and mask over the exposure (render() itself when the eye holds still).
RenderResult render_exposure(const Scene& scene, const RenderOptions& options,
                             const RenderProgress& progress = {});

/// Renders, exposes and labels the scene in memory: `document` is labels.json without its "files".
/// Throws InputError when the options are invalid.
RenderOutputs render_frame(const Scene& scene, const RenderOptions& options, const RenderProgress& progress = {});

/// render_frame, then writes the files into the output directory (created). Throws InputError
/// (before any long work) when the options are invalid or the directory cannot be made.
RenderOutputs run_render_job(const Scene& scene, const RenderJob& job, const RenderProgress& progress = {});

}  // namespace hmd::sim
