#include "hmd/workflow/track_job.hpp"

#include <filesystem>
#include <memory>

#include "hmd/calib/pupil_shape_trace.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/image_io.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/progress.hpp"
#include "hmd/sim/lens_mask.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/tracking/eye_image.hpp"
#include "hmd/tracking/overlay.hpp"

namespace hmd::workflow {
namespace {

namespace fs = std::filesystem;

tracking::TrackerOptions tracker_options(const TrackJob& j) {
  tracking::TrackerOptions options;
  options.keep_candidates = j.candidates;
  if (j.min_confidence) {
    if (!(*j.min_confidence >= 0.0 && *j.min_confidence <= 1.0))
      throw ParameterError("min_confidence", "expected 0 … 1, got " + std::to_string(*j.min_confidence));
    options.hybrid.min_confidence = *j.min_confidence;
  }
  const std::optional<tracking::TrackMethod> method = tracking::parse_track_method(j.method);
  if (!method) throw ParameterError("method", "expected hybrid, stengel, starburst or threshold, got \"" + j.method + "\"");
  options.method = *method;
  const bool hybrid = options.method == tracking::TrackMethod::kHybrid;
  if (!hybrid && (j.sequence || j.candidates || j.min_confidence))
    throw ParameterError(j.sequence ? "sequence" : j.candidates ? "candidates" : "min_confidence",
                         "for the hybrid method only");
  const bool stengel = options.method == tracking::TrackMethod::kStengel;
  if (j.eye_center && !stengel) throw ParameterError("eye_center", "p_E is for the stengel method only");
  options.eye_center_px = j.eye_center;
  if (!j.headset.empty() && !stengel) throw ParameterError("headset", "the shape prior is for the stengel method only");
  if (j.headset.empty() && !j.overrides.empty()) throw ParameterError("set", "overrides are for a headset; give one");
  if (!j.overlay.empty()) core::create_output_directory(j.overlay);
  return options;
}

/// The shape prior of the headset, whose camera must have the frames' size.
std::shared_ptr<const tracking::PupilShapePrior> shape_prior(const TrackJob& j, cv::Size frames) {
  const sim::Scene headset = sim::load_scene_file(j.headset, j.overrides);
  if (headset.camera.intrinsics.width != frames.width || headset.camera.intrinsics.height != frames.height)
    throw InputError(j.headset + ": the headset's eye camera is " + std::to_string(headset.camera.intrinsics.width) +
                     "x" + std::to_string(headset.camera.intrinsics.height) + " px but " + j.images.front() + " is " +
                     std::to_string(frames.width) + "x" + std::to_string(frames.height));
  try {
    return std::make_shared<const tracking::PupilShapePrior>(calib::build_pupil_shape_prior(headset));
  } catch (const InputError& e) {
    throw InputError(j.headset + ": " + e.what());  // too few pupils seen: name the headset
  }
}

}  // namespace

std::string track_frames(const TrackJob& j, const std::function<void(const std::string&)>& line) {
  if (j.images.empty()) throw ParameterError("images", "give frames");
  tracking::TrackerOptions options = tracker_options(j);
  // Every frame is checked before any output is written: a bad file stops the run with nothing written.
  const cv::Mat first = tracking::load_eye_image(j.images.front());
  for (size_t i = 1; i < j.images.size(); ++i) {
    const cv::Mat m = tracking::load_eye_image(j.images[i]);
    if (m.size() != first.size())
      throw InputError(j.images[i] + ": the frame is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                       " px but " + j.images.front() + " is " + std::to_string(first.cols) + "x" +
                       std::to_string(first.rows));
  }
  // The paper's methods work inside the lens: without a mask, from the first frame. The hybrid
  // detector searches the whole frame unless told otherwise.
  const bool hybrid = options.method == tracking::TrackMethod::kHybrid;
  const cv::Mat mask = !j.lens_mask.empty() ? tracking::load_lens_mask(j.lens_mask, first.size())
                       : hybrid             ? cv::Mat(first.size(), CV_8UC1, cv::Scalar(255))
                                            : tracking::lens_mask_from_image(first);
  if (cv::countNonZero(mask) == 0)
    throw InputError(j.images.front() + ": no lit lens region to take the lens mask from; give a lens mask");
  if (!options.eye_center_px) options.eye_center_px = tracking::lens_mask_centroid(mask);
  if (!j.headset.empty()) options.shape_prior = shape_prior(j, first.size());
  std::optional<tracking::PupilSequence> sequence;
  if (j.sequence) sequence.emplace(options);
  core::Progress progress("track", "frames", j.quiet);
  const int frames = static_cast<int>(j.images.size());
  for (int k = 0; k < frames; ++k) {
    const std::string& path = j.images[static_cast<size_t>(k)];
    const cv::Mat frame = tracking::load_eye_image(path);
    const tracking::PupilResult r = sequence ? sequence->track(frame, mask) : tracking::track_pupil(frame, mask, options);
    line(tracking::to_json(r, path, options.method).dump());
    if (!j.overlay.empty()) {
      const fs::path p(path);
      const std::string parent = p.parent_path().filename().string();
      const std::string name = (parent.empty() ? "" : parent + "_") + p.stem().string() + "_overlay.png";
      tracking::write_png((fs::path(j.overlay) / name).string(), tracking::draw_overlay(frame, r));
    }
    progress.update(k + 1, frames);
  }
  return tracking::to_string(options.method);
}

StepReport write_lens_mask(const std::string& scene_file, const std::vector<std::string>& overrides,
                           const std::string& from_image, int margin_px, const std::string& output) {
  if (scene_file.empty() == from_image.empty()) throw InputError("lens-mask: give either a scene or an image");
  if (margin_px < 0 || margin_px > 100)
    throw ParameterError("margin", "expected 0 … 100 px, got " + std::to_string(margin_px));
  cv::Mat mask;
  if (!scene_file.empty()) {
    const sim::Scene scene = sim::load_scene_file(scene_file, overrides);
    std::vector<std::uint8_t> pixels = sim::compute_lens_mask(scene);
    mask = cv::Mat(scene.camera.intrinsics.height, scene.camera.intrinsics.width, CV_8UC1, pixels.data()).clone();
  } else {
    mask = tracking::lens_mask_from_image(tracking::load_eye_image(from_image), margin_px);
    if (cv::countNonZero(mask) == 0) throw InputError(from_image + ": no lit lens region in the image");
  }
  tracking::write_png(output, mask);
  const int lens = cv::countNonZero(mask);
  StepReport r;
  r.document = {{"format", "hmdsim.lens-mask/1"},
                {"mask", output},
                {"from", scene_file.empty() ? from_image : scene_file},
                {"width", mask.cols},
                {"height", mask.rows},
                {"lens_pixels", lens},
                {"lens_fraction", static_cast<double>(lens) / static_cast<double>(mask.total())}};
  r.add("wrote %s: %dx%d px, %.1f %% of them see the lens", output.c_str(), mask.cols, mask.rows,
        100.0 * lens / static_cast<double>(mask.total()));
  return r;
}

}  // namespace hmd::workflow
