#include "hmd/workflow/gaze_job.hpp"

#include <algorithm>
#include <optional>

#include <nlohmann/json.hpp>

#include "hmd/core/error.hpp"
#include "hmd/core/progress.hpp"
#include "hmd/sim/lens_mask.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/user_eye.hpp"
#include "hmd/tracking/eye_image.hpp"
#include "hmd/tracking/pupil.hpp"

namespace hmd::workflow {
namespace {

nlohmann::json vec(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

}  // namespace

HeadsetFrameTracker::HeadsetFrameTracker(const sim::Scene& headset, const std::string& method)
    : size_(headset.camera.intrinsics.width, headset.camera.intrinsics.height),
      mask_bytes_(sim::compute_lens_mask(headset)) {
  const std::optional<tracking::TrackMethod> m = tracking::parse_track_method(method);
  if (!m || (*m != tracking::TrackMethod::kHybrid && *m != tracking::TrackMethod::kStengel))
    throw ParameterError("method", "expected hybrid or stengel, got \"" + method + "\"");
  mask_ = cv::Mat(size_, CV_8UC1, mask_bytes_.data()) != 0;
  options_.method = *m;
  options_.eye_center_px = tracking::lens_mask_centroid(mask_);
}

void HeadsetFrameTracker::check(const std::string& path, const std::string& headset_file) const {
  const cv::Mat m = tracking::load_eye_image(path);
  if (m.size() != size_)
    throw InputError(path + ": the frame is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                     " px but the headset's eye camera (" + headset_file + ") is " + std::to_string(size_.width) +
                     "x" + std::to_string(size_.height));
}

tracking::PupilResult HeadsetFrameTracker::track(const std::string& path) const {
  return tracking::track_pupil(tracking::load_eye_image(path), mask_, options_);
}

calib::GazeObservation HeadsetFrameTracker::observation(const tracking::PupilResult& tracked) {
  calib::GazeObservation o{tracked.ellipse.value(), {}};
  for (const tracking::Glint& g : tracked.glints) o.glints_px.push_back(g.center_px);
  return o;
}

void gaze_frames(const GazeJob& j, const std::function<void(const std::string&)>& line) {
  if (j.images.empty()) throw ParameterError("images", "give frames");
  if (j.headset.empty()) throw ParameterError("headset", "give the headset the frames were taken with");
  if (j.window < (j.pupils_only ? 3 : 1))
    throw ParameterError("window", std::string("must be at least ") + (j.pupils_only ? "3 frames with --pupils-only" : "1 frame") +
                                       ", got " + std::to_string(j.window));
  if (j.pupils_only && j.frames_alone)
    throw ParameterError("pupils_only",
                         "needs the frames as one recording (it refits the centre over them), not --frames-alone");
  if (const std::string why = j.options.validate(); !why.empty()) throw InputError("gaze: " + why);
  sim::Scene headset = sim::load_scene_file(j.headset, j.overrides);
  if (!j.user.empty()) headset = sim::with_user_file(headset, j.user);
  const HeadsetFrameTracker tracker(headset, j.method);
  for (const std::string& path : j.images) tracker.check(path, j.headset);  // every frame before any output
  const calib::ModelGazeSolver solver(headset, j.options);
  std::optional<calib::ModelGazeSequence> sequence;
  std::optional<calib::PupilEyeModel> pupils;
  if (j.pupils_only) {
    calib::PupilEyeModelOptions o;
    o.window = j.window;
    o.min_frames = std::min(o.min_frames, j.window);
    pupils.emplace(solver, o);
  } else if (!j.frames_alone) {
    sequence.emplace(solver, j.window);
  }
  core::Progress progress("gaze", "frames", j.quiet);
  const int frames = static_cast<int>(j.images.size());
  for (int k = 0; k < frames; ++k) {
    const std::string& path = j.images[static_cast<std::size_t>(k)];
    const tracking::PupilResult tracked = tracker.track(path);
    nlohmann::json doc = {{"image", path}, {"state", tracking::to_string(tracked.state)},
                          {"glints_seen", tracked.glints.size()}};
    if (tracked.ellipse) {
      const calib::GazeObservation o = HeadsetFrameTracker::observation(tracked);
      const calib::ModelGaze g = pupils ? pupils->track(o) : sequence ? sequence->track(o) : solver.solve(o);
      doc["solved"] = g.solved;
      if (!g.solved) {
        doc["why"] = g.why;
      } else {
        doc["eye_center_mm"] = vec(g.eye_center_in_hmd);
        doc["cornea_center_mm"] = vec(g.cornea_center_in_hmd);
        doc["pupil_center_mm"] = vec(g.pupil_center_in_hmd);
        doc["optical_axis"] = vec(g.optical_axis);
        doc["visual_axis"] = vec(g.visual_axis);
        doc["yaw_deg"] = g.yaw_deg;
        doc["pitch_deg"] = g.pitch_deg;
        doc["pupil_diameter_mm"] = g.pupil_diameter_mm;
        doc["display_px"] = g.display_px ? vec(*g.display_px) : nlohmann::json(nullptr);
        doc["center_from_glints"] = g.center_from_glints;
        doc["glints_used"] = g.glints_used;
        doc["glint_rms_deg"] = g.glint_rms_deg;
        doc["pupil_rms_mm"] = g.pupil_rms_mm;
        doc["frame_center_mm"] = g.frame_center_in_hmd ? vec(*g.frame_center_in_hmd) : nlohmann::json(nullptr);
        doc["window_frames"] = g.window_frames;
        if (pupils) doc["center_from_pupils"] = g.window_frames > 0;
      }
    } else {
      doc["solved"] = false;
      doc["why"] = tracked.note.empty() ? "no pupil" : tracked.note;
    }
    line(doc.dump());
    progress.update(k + 1, frames);
  }
}

}  // namespace hmd::workflow
