#include "hmd/workflow/user_step.hpp"

#include "frames.hpp"
#include "hmd/calib/gaze_eval.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/progress.hpp"
#include "hmd/sim/capture_set.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/user_eye.hpp"
#include "hmd/workflow/gaze_job.hpp"

namespace hmd::workflow {
namespace {

nlohmann::json point_json(const std::optional<optics::Vec2>& p) {
  return p ? nlohmann::json{p->x(), p->y()} : nlohmann::json(nullptr);
}

}  // namespace

StepReport capture_gaze_step(const GazeCaptureOptions& o) {
  if (o.spp < 1) throw ParameterError("spp", "must be at least 1, got " + std::to_string(o.spp));
  const sim::Scene headset = sim::load_scene_file(o.headset, o.overrides);
  const sim::Scene scene = o.draw_user ? sim::with_user(headset, sim::draw_user(headset.eye, *o.draw_user)) : headset;
  // The targets come from the headset's own eye: the display shows them before it knows the user.
  const std::vector<optics::Vec2> targets = calib::fixation_targets(headset, o.targets, o.spread_deg);
  std::vector<sim::SensorImage> frames;
  nlohmann::json rotations = nlohmann::json::array();
  core::Progress progress("capture gaze", "targets", o.quiet);
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const std::optional<calib::LookingAt> seen =
        calib::render_looking_at(scene, targets[i], {}, o.spp, o.seed * 7919u + i);
    if (!seen)
      throw InputError("capture gaze: the eye cannot look at the target at (" + core::format_number(targets[i].x()) +
                       ", " + core::format_number(targets[i].y()) + ") px through the lens");
    frames.push_back(seen->image);
    rotations.push_back({seen->rotation.yaw_deg, seen->rotation.pitch_deg});
    progress.update(static_cast<int>(i) + 1, static_cast<int>(targets.size()));
  }
  progress.finish();
  nlohmann::json truth = sim::user_json(sim::user_of(scene.eye));
  truth.erase("format");
  truth.erase("sigma");
  truth["rotations_deg"] = rotations;
  truth["pupil_diameter_mm"] = 2.0 * scene.eye.pupil_radius;
  if (o.draw_user) truth["drawn_with_seed"] = *o.draw_user;
  const sim::CaptureManifest m = sim::write_gaze_captures(scene, frames, targets, truth, o.seed, o.output);
  StepReport r;
  r.document = {{"format", "hmdsim.capture-summary/1"}, {"step", "gaze"}, {"manifest", m.file},
                {"images", m.images.size()}};
  r.add("wrote %zu fixation frames and %s", m.images.size(), m.file.c_str());
  return r;
}

GazeCalibrationReport calibrate_gaze_step(const GazeCalibrationOptions& o) {
  if (o.headset.empty()) throw ParameterError("headset", "give the calibrated headset the frames were taken with");
  const sim::Scene headset = sim::load_scene_file(o.headset, o.overrides);
  const sim::CaptureManifest m = detail::read_set(o.capture, "gaze");
  const HeadsetFrameTracker tracker(headset, o.method);
  for (const std::string& path : m.images) tracker.check(path, o.headset);
  std::vector<calib::Fixation> fixations;
  std::vector<std::size_t> image_of;  // the fixations' images
  nlohmann::json lost = nlohmann::json::array();
  for (std::size_t i = 0; i < m.images.size(); ++i) {
    const tracking::PupilResult tracked = tracker.track(m.images[i]);
    if (!tracked.ellipse) {
      lost.push_back({{"image", m.images[i]}, {"why", tracked.note.empty() ? "no pupil" : tracked.note}});
      continue;
    }
    fixations.push_back({HeadsetFrameTracker::observation(tracked), m.fixations_px[i]});
    image_of.push_back(i);
  }
  GazeCalibrationReport r;
  r.calibration = calib::calibrate_user(headset, fixations, o.fit);
  const calib::UserCalibration& c = r.calibration;
  const sim::UserEye& u = c.user;
  if (const std::string why = sim::user_range_problem(u); !why.empty())
    throw InputError("calibrate gaze: the fit is not a human eye (" + why +
                     "): the frames do not fit this headset; check --headset and the tracked pupils");
  nlohmann::json per_frame = nlohmann::json::array();
  for (std::size_t k = 0; k < c.fixations.size(); ++k) {
    const calib::FixationFit& f = c.fixations[k];
    nlohmann::json j = {{"image", m.images[image_of[k]]},
                        {"target_px", point_json(fixations[k].target_px)},
                        {"used", f.used}};
    if (!f.used) {
      j["why"] = f.why;
    } else {
      j.update({{"headset_eye_px", point_json(f.before_px)}, {"headset_eye_error_deg", f.before_deg},
                {"user_px", point_json(f.after_px)}, {"user_error_deg", f.after_deg},
                {"glints_used", f.glints_used}, {"pupil_diameter_mm", f.pupil_diameter_mm},
                {"glint_rms_deg", f.glint_rms_deg}, {"pupil_rms_mm", f.pupil_rms_mm}});
    }
    per_frame.push_back(j);
  }
  r.document = sim::user_json(u);
  r.document["calibration"] = {{"capture", m.file},
                               {"headset", o.headset},
                               {"method", o.method},
                               {"fitted_conic", o.fit.fit_conic},
                               {"frames", m.images.size()},
                               {"frames_used", c.frames_used},
                               {"fixation_rms_deg", c.fixation_rms_deg},
                               {"iterations", c.iterations},
                               {"fixations", per_frame},
                               {"lost", lost}};
  r.add("user eye: kappa %.3f° / %.3f° (1σ %.3f / %.3f), cornea %.3f mm (1σ %.3f), conic %.3f%s, apex distance "
        "%.3f mm (1σ %.3f)",
        u.kappa_horizontal_deg, u.kappa_vertical_deg, u.sigma.kappa_horizontal_deg, u.sigma.kappa_vertical_deg,
        u.cornea_radius_mm, u.sigma.cornea_radius_mm, u.cornea_conic, o.fit.fit_conic ? "" : " (held)",
        u.apex_distance_mm, u.sigma.apex_distance_mm);
  r.add("eye centre %.3f, %.3f, %.3f mm (1σ %.3f, %.3f, %.3f); %d of %zu fixations used, %.3f° rms after",
        u.eye_center_in_hmd.x(), u.eye_center_in_hmd.y(), u.eye_center_in_hmd.z(), u.sigma.eye_center_mm.x(),
        u.sigma.eye_center_mm.y(), u.sigma.eye_center_mm.z(), c.frames_used, m.images.size(), c.fixation_rms_deg);
  if (!m.truth.is_null() && m.truth.contains("kappa_horizontal_deg")) {
    const auto t = [&](const char* key) { return m.truth.at(key).get<double>(); };
    const std::vector<double> tc = m.truth.at("eye_center_mm").get<std::vector<double>>();
    const double centre = (u.eye_center_in_hmd - optics::Vec3(tc[0], tc[1], tc[2])).norm();
    r.document["error_vs_truth"] = {{"kappa_horizontal_deg", u.kappa_horizontal_deg - t("kappa_horizontal_deg")},
                                    {"kappa_vertical_deg", u.kappa_vertical_deg - t("kappa_vertical_deg")},
                                    {"cornea_anterior_radius_mm", u.cornea_radius_mm - t("cornea_anterior_radius_mm")},
                                    {"cornea_conic", u.cornea_conic - t("cornea_conic")},
                                    {"apex_distance_mm", u.apex_distance_mm - t("apex_distance_mm")},
                                    {"eye_center_mm", centre}};
    r.add("vs truth: kappa %+.3f° / %+.3f°, cornea %+.4f mm, apex distance %+.4f mm, eye centre %.4f mm",
          u.kappa_horizontal_deg - t("kappa_horizontal_deg"), u.kappa_vertical_deg - t("kappa_vertical_deg"),
          u.cornea_radius_mm - t("cornea_anterior_radius_mm"), u.apex_distance_mm - t("apex_distance_mm"), centre);
  }
  r.write(o.output);
  return r;
}

}  // namespace hmd::workflow
