#include "hmd/workflow/lut_jobs.hpp"

#include <chrono>
#include <filesystem>
#include <numbers>
#include <optional>

#include "hmd/core/error.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/progress.hpp"
#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/sim/capture_set.hpp"
#include "hmd/sim/geometry_json.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/user_eye.hpp"
#include "hmd/tracking/overlay.hpp"

namespace hmd::workflow {
namespace {

/// The headset scene with --eye checked against the eye it models.
sim::Scene load_headset(const std::string& path, const std::vector<std::string>& overrides,
                        const std::string& eye) {
  sim::Scene scene = sim::load_scene_file(path, overrides);
  if (!eye.empty() && eye != "left" && eye != "right")
    throw ParameterError("eye", "expected left or right, got \"" + eye + "\"");
  if (!eye.empty() && eye != scene.eye.side)
    throw InputError(path + ": /eye/side: the headset models the " + scene.eye.side + " eye, not the " + eye +
                     " (give a scene of that eye's side)");
  return scene;
}

nlohmann::json vec2(const Eigen::Vector2d& v) {
  return {v.x(), v.y()};
}
/// The eye camera as a pinhole eye model sees it (calib::camera_from_hmd_through_mirror): the
/// scene file's camera form and that map (row-major, translation in mm), for comparing such a
/// model's answers with the truth.
nlohmann::json unfolded_camera_json(const sim::Scene& scene) {
  const Eigen::Matrix4d m = calib::camera_from_hmd_through_mirror(scene);
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  nlohmann::json c = sim::camera_json(scene.camera.intrinsics);
  c["camera_from_hmd_through_mirror"] = rows;
  return c;
}

/// A table and the headset file it must have been built from.
gaze_lut::GazeLutIndex read_lut_for(const std::string& lut, const std::string& headset) {
  return gaze_lut::GazeLutIndex(gaze_lut::read_gaze_lut(lut, gaze_lut::headset_file_hash(headset)));
}

nlohmann::json summary_json(const calib::GazeEvaluation& e) {
  return {{"targets", e.targets.size()},     {"unreachable", e.unreachable}, {"lost", e.lost},
          {"median_deg", e.median_deg},      {"p95_deg", e.p95_deg},         {"max_deg", e.max_deg},
          {"median_screen_px", e.median_px}, {"max_screen_px", e.max_px}};
}

}  // namespace

StepReport build_gaze_lut_job(const LutBuildJob& j) {
  if (const std::string why = j.options.validate(); !why.empty()) throw InputError("lut build: " + why);
  const sim::Scene scene = load_headset(j.headset, j.overrides, j.eye);
  calib::LutBuildReport report;
  const gaze_lut::GazeLut lut =
      calib::build_gaze_lut(scene, gaze_lut::headset_file_hash(j.headset), j.options, &report);
  core::write_file_atomically(j.output, gaze_lut::encode_gaze_lut(lut));
  if (!j.csv.empty()) core::write_file_atomically(j.csv, gaze_lut::gaze_lut_csv(lut));
  StepReport r;
  r.document = {{"output", j.output},
                {"eye", scene.eye.side},
                {"rotations", report.requested},
                {"samples", report.kept},
                {"triangles", lut.triangles.size()},
                {"dropped", report.dropped},
                {"seconds", report.seconds}};
  r.add("wrote %s: %s eye, %d of %d rotations, %zu triangles, %.1f s", j.output.c_str(),
        scene.eye.side.c_str(), report.kept, report.requested, lut.triangles.size(), report.seconds);
  for (size_t i = 0; i < report.dropped.size() && i < 5; ++i)
    r.add("  left out: %s", report.dropped[i].c_str());
  if (report.dropped.size() > 5) r.add("  … and %zu more (--json lists all)", report.dropped.size() - 5);
  return r;
}

StepReport build_glint_lut_job(const GlintLutJob& j) {
  if (const std::string why = j.options.validate(); !why.empty()) throw InputError("lut glint: " + why);
  const sim::Scene scene = sim::load_scene_file(j.headset, j.overrides);
  core::Progress progress("lut glint", "eye positions", j.quiet);
  const auto t0 = std::chrono::steady_clock::now();
  const calib::GlintLut lut =
      calib::build_glint_lut(scene, gaze_lut::headset_file_hash(j.headset), j.options,
                             [&](int done, int total) { progress.update(done, total); });
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  core::write_file_atomically(j.output, calib::encode_glint_lut(lut));
  const calib::EyeLocation centre = calib::locate_eye(lut, lut.nodes[lut.nodes.size() / 2].features, scene);
  StepReport r;
  r.document = {{"output", j.output},
                {"nodes", lut.nodes.size()},
                {"dropped", lut.dropped},
                {"polynomial_rms_px", centre.model_rms_px},
                {"seconds", seconds}};
  if (j.check > 0) {
    const calib::GlintLutCheck c = calib::check_glint_lut(scene, lut, j.check);
    r.document["check"] = {{"checked", c.checked},
                           {"untraceable", c.untraceable},
                           {"median_mm", c.median_mm},
                           {"max_mm", c.max_mm},
                           {"max_z_mm", c.max_z_mm}};
  }
  r.add("wrote %s: %zu eye positions (%zu left out), polynomial misfit %.4f px RMS, %.1f s", j.output.c_str(),
        lut.nodes.size(), lut.dropped.size(), centre.model_rms_px, seconds);
  if (j.check > 0)
    r.add("held out: %d eye positions, error median %.4f mm, max %.4f mm (z %.4f mm)",
          r.document["check"]["checked"].get<int>(), r.document["check"]["median_mm"].get<double>(),
          r.document["check"]["max_mm"].get<double>(), r.document["check"]["max_z_mm"].get<double>());
  return r;
}

StepReport inspect_gaze_lut_job(const LutInspectJob& j) {
  if (j.check > 0 && j.headset.empty())
    throw ParameterError("check", "give the headset, the scene the table was built from");
  std::optional<std::uint64_t> hash;
  if (!j.headset.empty()) hash = gaze_lut::headset_file_hash(j.headset);
  const gaze_lut::GazeLutIndex index(gaze_lut::read_gaze_lut(j.lut, hash));
  std::optional<calib::LutCheck> check;
  if (j.check > 0)
    check = calib::check_gaze_lut(sim::load_scene_file(j.headset, j.overrides), index, j.options, j.check);
  tracking::write_png(j.output, calib::draw_gaze_lut(index.lut(), check ? &*check : nullptr));
  StepReport r;
  r.document = {{"output", j.output},
                {"samples", index.lut().samples.size()},
                {"triangles", index.lut().triangles.size()},
                {"sampling", index.lut().sampling}};
  if (check)
    r.document["check"] = {{"held_out", check->points.size()}, {"untraceable", check->untraceable},
                           {"outside", check->outside},        {"median_deg", check->median_deg},
                           {"p95_deg", check->p95_deg},        {"max_deg", check->max_deg},
                           {"median_px", check->median_px},    {"max_px", check->max_px}};
  r.add("wrote %s: %zu samples, %zu triangles", j.output.c_str(), index.lut().samples.size(),
        index.lut().triangles.size());
  if (check)
    r.add(
        "held out %zu rotations (%d outside the table, %d untraceable): view error median %.4f, p95 %.4f, "
        "max %.4f deg; screen error median %.3f, max %.3f px",
        check->points.size(), check->outside, check->untraceable, check->median_deg, check->p95_deg,
        check->max_deg, check->median_px, check->max_px);
  return r;
}

GazeEvalReport evaluate_gaze_job(const GazeEvalJob& j) {
  if (const std::string why = j.options.validate(); !why.empty()) throw InputError("eval gaze: " + why);
  if (!j.baseline_lut.empty() && j.baseline_headset.empty())
    throw ParameterError("baseline_headset", "missing: the headset file the baseline LUT was built from");
  if (j.baseline_lut.empty() && !j.baseline_headset.empty())
    throw ParameterError("baseline_lut", "missing: the table to evaluate with the baseline headset");
  const sim::Scene headset = sim::load_scene_file(j.headset, j.overrides);
  std::optional<sim::UserEye> user;
  if (j.draw_user) user = sim::draw_user(headset.eye, *j.draw_user);
  const sim::Scene scene = user ? sim::with_user(headset, *user) : headset;
  const gaze_lut::GazeLutIndex lut = read_lut_for(j.lut, j.lut_headset.empty() ? j.headset : j.lut_headset);
  std::vector<const gaze_lut::GazeLutIndex*> tables = {&lut};
  std::optional<gaze_lut::GazeLutIndex> baseline;
  if (!j.baseline_lut.empty())
    tables.push_back(&baseline.emplace(read_lut_for(j.baseline_lut, j.baseline_headset)));
  std::optional<calib::ModelGazeSolver> model;
  if (j.model_gaze)
    model.emplace(j.lut_headset.empty() ? headset : sim::load_scene_file(j.lut_headset), j.model);
  core::Progress progress("eval gaze", "targets", j.quiet);
  GazeEvalReport r;
  r.evaluations = calib::evaluate_gaze(
      scene, tables, j.options, [&](int done, int total) { progress.update(done, total); },
      model ? &*model : nullptr);
  const calib::GazeEvaluation& e = r.evaluations.front();
  nlohmann::json targets = nlohmann::json::array();
  const calib::GazeTarget* worst = nullptr;
  for (const calib::GazeTarget& t : e.targets) {
    nlohmann::json p = {{"target_px", vec2(t.target_px)},
                        {"yaw_deg", t.rotation.yaw_deg},
                        {"pitch_deg", t.rotation.pitch_deg},
                        {"state", t.state},
                        {"pupil_px", t.pupil_px ? vec2(*t.pupil_px) : nlohmann::json()},
                        {"truth",
                         {{"eye_center_mm", sim::vec3_json(t.true_eye_center_in_hmd)},
                          {"optical_axis", sim::vec3_json(t.true_optical_axis_in_hmd)},
                          {"pupil_diameter_mm", t.true_pupil_diameter_mm}}},
                        {"screen_px", t.screen_px ? vec2(*t.screen_px) : nlohmann::json()},
                        {"inside", t.inside}};
    if (t.pupil_ellipse)
      p["pupil_ellipse"] = {{"center_px", vec2(t.pupil_ellipse->center)},
                            {"axes_px", {2.0 * t.pupil_ellipse->semi_major, 2.0 * t.pupil_ellipse->semi_minor}},
                            {"angle_deg", t.pupil_ellipse->angle * 180.0 / std::numbers::pi}};
    if (t.screen_px) {
      p["screen_error_px"] = t.screen_error_px;
      p["angle_error_deg"] = t.angle_error_deg;
      if (!worst || t.angle_error_deg > worst->angle_error_deg) worst = &t;
    }
    targets.push_back(p);
  }
  r.document = {{"summary", summary_json(e)},
                {"per_target", targets},
                {"tracker", tracking::to_string(j.options.tracker)},
                {"camera", unfolded_camera_json(scene)}};
  if (user) {
    r.document["user"] = sim::user_json(*user);
    r.document["user"].erase("format");
    r.document["user"].erase("sigma");
    r.document["user"]["drawn_with_seed"] = *j.draw_user;
  }
  if (baseline)
    r.document["baseline"] = {{"lut", j.baseline_lut}, {"summary", summary_json(r.evaluations[1])}};
  if (j.options.slip.any())
    r.document["slip"] = {{"translation_mm",
                           {j.options.slip.translation_mm.x(), j.options.slip.translation_mm.y(),
                            j.options.slip.translation_mm.z()}},
                          {"yaw_deg", j.options.slip.yaw_deg},
                          {"pitch_deg", j.options.slip.pitch_deg}};
  // The model-based gaze: each frame alone, the frames as one recording, their pupils alone.
  constexpr const char* kModelKeys[] = {"model_gaze", "model_gaze_sequence", "model_gaze_pupils"};
  constexpr const char* kModelNames[] = {"each frame alone", "the frames as one recording",
                                         "the recording's pupils alone (centre refitted, no glints)"};
  const std::size_t first_model = tables.size();
  for (std::size_t v = first_model; model && v < r.evaluations.size(); ++v) {
    const calib::GazeEvaluation& m = r.evaluations[v];
    nlohmann::json per = nlohmann::json::array();
    for (const calib::GazeTarget& t : m.targets) {
      nlohmann::json p = {{"target_px", vec2(t.target_px)},
                          {"state", t.state},
                          {"glints_seen", t.glints_seen},
                          {"glints_used", t.glints_used}};
      if (!t.why.empty()) p["why"] = t.why;
      if (t.screen_px) {
        p["screen_px"] = vec2(*t.screen_px);
        p["angle_error_deg"] = t.angle_error_deg;
        p["optical_axis_error_deg"] = *t.optical_axis_error_deg;
        p["eye_center_error_mm"] = *t.eye_center_error_mm;
        p["pupil_diameter_error_mm"] = *t.pupil_diameter_error_mm;
        p["center_from_glints"] = t.center_from_glints;
        p["window_frames"] = t.window_frames;
      }
      per.push_back(p);
    }
    nlohmann::json summary = summary_json(m);
    summary["center_from_glints"] = m.center_from_glints;
    summary["eye_center_error_mm"] = {{"median", m.center_median_mm}, {"p95", m.center_p95_mm}};
    summary["pupil_diameter_error_mm"] = {{"median", m.pupil_median_mm}, {"p95", m.pupil_p95_mm}};
    r.document[kModelKeys[v - first_model]] = {{"summary", summary}, {"per_target", per}};
  }
  if (!j.output.empty()) {
    std::filesystem::create_directories(j.output);
    const std::string dir = j.output + "/";
    core::write_file_atomically(dir + "gaze_eval.json", r.document.dump(2) + "\n");
    tracking::write_png(dir + "gaze_error.png",
                        calib::draw_gaze_errors(e, static_cast<int>(lut.lut().screen_px[0]),
                                                static_cast<int>(lut.lut().screen_px[1])));
  }
  r.add(
      "%zu targets (%d unreachable through the lens, %d without a pupil): angular error median %.3f, p95 "
      "%.3f, max %.3f deg; screen error median %.2f, max %.2f px",
      e.targets.size(), e.unreachable, e.lost, e.median_deg, e.p95_deg, e.max_deg, e.median_px, e.max_px);
  if (worst)
    r.add("largest at target (%.1f, %.1f) px, eye yaw %.2f, pitch %.2f deg: %.3f deg", worst->target_px.x(),
          worst->target_px.y(), worst->rotation.yaw_deg, worst->rotation.pitch_deg, worst->angle_error_deg);
  if (baseline)
    r.add("baseline %s on the same frames: median %.3f, p95 %.3f, max %.3f deg", j.baseline_lut.c_str(),
          r.evaluations[1].median_deg, r.evaluations[1].p95_deg, r.evaluations[1].max_deg);
  for (std::size_t v = first_model; model && v < r.evaluations.size(); ++v) {
    const calib::GazeEvaluation& m = r.evaluations[v];
    r.add("model-based gaze, %s (%d without a solution, the centre from glints in %d): median %.3f, p95 %.3f, "
          "max %.3f deg; eye centre error median %.3f, p95 %.3f mm; pupil diameter error median %.4f, p95 %.4f mm",
          kModelNames[v - first_model], m.lost, m.center_from_glints,
          m.median_deg, m.p95_deg, m.max_deg, m.center_median_mm, m.center_p95_mm, m.pupil_median_mm, m.pupil_p95_mm);
  }
  if (!j.output.empty())
    r.add("wrote %s/gaze_eval.json and %s/gaze_error.png", j.output.c_str(), j.output.c_str());
  return r;
}

}  // namespace hmd::workflow
