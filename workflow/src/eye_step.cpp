#include "hmd/workflow/eye_step.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "frames.hpp"
#include "hmd/calib/gaze_eval.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/progress.hpp"
#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/sim/capture_set.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/tracking/eye_image.hpp"
#include "hmd/tracking/overlay.hpp"

namespace hmd::workflow {
namespace {

namespace fs = std::filesystem;
using sim::vec3_json;

nlohmann::json features_json(const calib::GlintFeatures& g) {
  return {{"glint_center_px", {g.glint_center_px.x(), g.glint_center_px.y()}},
          {"glint_diameter_px", g.glint_diameter_px},
          {"pupil_center_px", {g.pupil_center_px.x(), g.pupil_center_px.y()}},
          {"glints", g.glints},
          {"ring_rms_px", g.ring_rms_px},
          {"ring_glints", g.ring_glints}};
}

/// The tracker's drawing, and the glint ring step 6 measured (its mean circle and centre, magenta).
void draw_registered(const std::string& path, const cv::Mat& frame, const tracking::PupilResult& tracked,
                     const calib::GlintFeatures& g) {
  const cv::Mat rgb = tracking::draw_overlay(frame, tracked);
  const cv::Point centre(static_cast<int>(std::lround(g.glint_center_px.x() * 16)),
                         static_cast<int>(std::lround(g.glint_center_px.y() * 16)));
  cv::circle(rgb, centre, static_cast<int>(std::lround(g.glint_diameter_px * 8)), {255, 0, 255}, 1, cv::LINE_AA, 4);
  cv::drawMarker(rgb, cv::Point(centre.x / 16, centre.y / 16), {255, 0, 255}, cv::MARKER_TILTED_CROSS, 7);
  tracking::write_png(path, rgb);
}

}  // namespace

EyeCaptureReport capture_eye_step(const EyeCaptureOptions& o) {
  // The simulated user is the headset with the overrides (the truth); the loop's controller knows
  // only the model. The tracker's lens mask comes from the first frame (as `hmdsim track` takes it).
  const sim::Scene scene = sim::load_scene_file(o.headset, o.overrides);
  const sim::Scene model = sim::load_scene_file(o.model.empty() ? o.headset : o.model);
  if (const std::string why = o.registration.validate(); !why.empty()) throw InputError("capture eye: " + why);
  const Eigen::Matrix2d step = calib::display_from_image_step(model);
  cv::Mat mask;
  const tracking::TrackerOptions tracker = calib::gaze_chain_tracker();
  std::vector<sim::SensorImage> frames;
  nlohmann::json rotations = nlohmann::json::array();
  core::Progress progress("capture eye", "steps", o.quiet);
  const auto look = [&](const optics::Vec2& marker, int k) -> std::optional<calib::GlintFeatures> {
    const std::optional<calib::LookingAt> seen =
        calib::render_looking_at(scene, marker, {}, o.spp, o.seed * 7919u + static_cast<std::uint64_t>(k));
    if (!seen) return std::nullopt;
    frames.push_back(seen->image);
    rotations.push_back({seen->rotation.yaw_deg, seen->rotation.pitch_deg});
    const cv::Mat frame = calib::frame_from_sensor(seen->image);
    if (mask.empty()) mask = tracking::lens_mask_from_image(frame);
    const tracking::PupilResult tracked = tracking::track_pupil(frame, mask, tracker);
    const std::optional<calib::GlintFeatures> g =
        tracked.ellipse ? calib::frame_glint_features(frame, *tracked.ellipse) : std::nullopt;
    char status[96];
    std::snprintf(status, sizeof status, "step %d, |c_g - c_p| = %.3f px", k + 1,
                  g ? (g->glint_center_px - g->pupil_center_px).norm() : -1.0);
    progress.status(status);
    return g;
  };
  const optics::Vec2 centre(0.5 * model.display.width_px - 0.5, 0.5 * model.display.height_px - 0.5);
  const calib::Registration reg = calib::register_eye(look, step, centre, o.registration);
  progress.finish();
  if (frames.empty()) throw InputError("capture eye: the eye cannot look at the display's centre through the lens");
  nlohmann::json steps = nlohmann::json::array();
  for (const calib::RegistrationStep& st : reg.steps) {
    nlohmann::json j = {{"marker_px", {st.marker_px.x(), st.marker_px.y()}}};
    if (st.features) j.update(features_json(*st.features));
    steps.push_back(j);
  }
  const nlohmann::json truth = {{"eye_center_mm", vec3_json(scene.eye.center_in_hmd)},
                                {"eye_to_lens_mm", calib::eye_to_lens_distance(scene, scene.eye.center_in_hmd)},
                                {"rotations_deg", rotations}};
  const sim::CaptureManifest m = sim::write_eye_captures(scene, frames, steps, reg.converged, truth, o.seed, o.output);
  EyeCaptureReport r;
  r.converged = reg.converged;
  r.steps = static_cast<int>(reg.steps.size());
  r.document = {{"format", "hmdsim.capture-summary/1"}, {"step", "eye"},         {"manifest", m.file},
                {"images", m.images.size()},             {"converged", reg.converged}, {"steps", r.steps}};
  r.add("wrote %zu registration frames (%s) and %s", m.images.size(), reg.converged ? "converged" : "did not converge",
        m.file.c_str());
  return r;
}

void require_converged(const EyeCaptureReport& r) {
  if (!r.converged)
    throw InputError("capture eye: the registration did not converge in " + std::to_string(r.steps) +
                     " steps (the set is written for inspection)");
}

EyeStepReport calibrate_eye_step(const EyeStepOptions& o) {
  const sim::Scene headset = sim::load_scene_file(o.headset);
  const calib::GlintLut lut = calib::read_glint_lut(o.glint_lut, gaze_lut::headset_file_hash(o.headset));
  const sim::CaptureManifest m = detail::read_set(o.capture, "eye");
  const std::string& image = m.images.back();
  const cv::Mat frame = detail::load_frame_for(image, headset.camera.intrinsics, "the headset's camera is");
  const cv::Mat mask = tracking::lens_mask_from_image(tracking::load_eye_image(m.images.front()));
  if (cv::countNonZero(mask) == 0) throw InputError(m.images.front() + ": no lit lens region to take the lens mask from");
  const tracking::PupilResult tracked = tracking::track_pupil(frame, mask, calib::gaze_chain_tracker());
  const std::optional<calib::GlintFeatures> g =
      tracked.ellipse ? calib::frame_glint_features(frame, *tracked.ellipse) : std::nullopt;
  if (!g)
    throw InputError(image + ": no " + std::string(tracked.ellipse ? "glint ring (five or more glints)" : "pupil") +
                     " in the registered frame");
  const double miss = (g->glint_center_px - g->pupil_center_px).norm();
  if (miss > o.max_miss_px)
    throw InputError(image + ": not registered: the glint ring's centre is " + core::format_number(miss) +
                     " px from the pupil centre (at most " + core::format_number(o.max_miss_px) +
                     "; run the registration until it converges)");
  EyeStepReport r;
  r.location = calib::locate_eye(lut, *g, headset);
  const calib::EyeLocation& loc = r.location;
  if (!o.overlay.empty()) {
    fs::create_directories(o.overlay);
    draw_registered(detail::overlay_path(o.overlay, image), frame, tracked, *g);
  }
  r.document = {{"format", "hmdsim.eye-position/1"},
                {"eye_center_mm", vec3_json(loc.eye_center_mm)},
                {"eye_to_lens_mm", loc.eye_to_lens_mm},
                {"eye_center_sd_mm", vec3_json(loc.eye_center_sd_mm)},
                {"eye_to_lens_sd_mm", loc.eye_to_lens_sd_mm},
                {"features", features_json(*g)},
                {"feature_residual_px", loc.feature_residual_px},
                {"lut_polynomial_rms_px", loc.model_rms_px},
                {"inside_lut", loc.inside},
                {"registration_steps", m.images.size()},
                {"registered_miss_px", miss}};
  if (!m.truth.is_null()) {
    const std::vector<double> t = m.truth.at("eye_center_mm").get<std::vector<double>>();
    const optics::Vec3 truth(t[0], t[1], t[2]);
    r.document["error_vs_truth"] = {{"eye_center_mm", (loc.eye_center_mm - truth).norm()},
                                    {"eye_center_xyz_mm", vec3_json(loc.eye_center_mm - truth)},
                                    {"eye_to_lens_mm", loc.eye_to_lens_mm - m.truth.at("eye_to_lens_mm").get<double>()}};
  }
  r.add("eye centre %.4f, %.4f, %.4f mm (1σ %.4f, %.4f, %.4f), %.4f mm from the lens (1σ %.4f); glint ring %.3f "
        "px across, %.3f px from the pupil centre; LUT residual %.4f px%s",
        loc.eye_center_mm.x(), loc.eye_center_mm.y(), loc.eye_center_mm.z(), loc.eye_center_sd_mm.x(),
        loc.eye_center_sd_mm.y(), loc.eye_center_sd_mm.z(), loc.eye_to_lens_mm, loc.eye_to_lens_sd_mm,
        g->glint_diameter_px, miss, loc.feature_residual_px, loc.inside ? "" : " (outside the LUT's grid)");
  if (r.document.contains("error_vs_truth"))
    r.add("vs truth: eye centre %.4f mm, eye-to-lens %+.4f mm", r.document["error_vs_truth"]["eye_center_mm"].get<double>(),
          r.document["error_vs_truth"]["eye_to_lens_mm"].get<double>());
  r.write(o.output);
  return r;
}

optics::Vec3 read_eye_position(const std::string& path) {
  const core::JsonDocument doc = core::JsonDocument::from_file(path);
  core::ObjectReader r(doc, "");
  if (r.string("format") != "hmdsim.eye-position/1") r.fail("format", "expected \"hmdsim.eye-position/1\"");
  const std::vector<double> v = r.numbers("eye_center_mm");
  if (v.size() != 3) r.fail("eye_center_mm", "expected 3 numbers");
  return optics::Vec3(v[0], v[1], v[2]);
}

}  // namespace hmd::workflow
