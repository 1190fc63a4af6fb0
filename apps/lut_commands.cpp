#include "lut_commands.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli_util.hpp"
#include "hmd/calib/eye_position.hpp"
#include "hmd/calib/gaze_eval.hpp"
#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/progress.hpp"
#include "hmd/sim/image_io.hpp"
#include "hmd/core/output.hpp"
#include "hmd/sim/scene_file.hpp"

namespace hmd::app {
namespace {

/// The headset scene with --eye checked against the eye it models.
sim::Scene load_headset(const std::string& path, const std::vector<std::string>& overrides,
                        const std::string& eye) {
  sim::Scene scene = sim::load_scene_file(path, overrides);
  if (!eye.empty() && eye != "left" && eye != "right")
    throw InputError("--eye: expected left or right, got \"" + eye + "\"");
  if (!eye.empty() && eye != scene.eye.side)
    throw InputError(path + ": /eye/side: the headset models the " + scene.eye.side + " eye, not the " + eye +
                     " (give a scene of that eye's side)");
  return scene;
}

}  // namespace

void run_lut_build(const LutBuildFlags& f) {
  if (const std::string why = f.options.validate(); !why.empty()) throw InputError("lut build: " + why);
  const sim::Scene scene = load_headset(f.headset, f.overrides, f.eye);
  calib::LutBuildReport report;
  const gaze_lut::GazeLut lut =
      calib::build_gaze_lut(scene, gaze_lut::headset_file_hash(f.headset), f.options, &report);
  core::write_file_atomically(f.output, gaze_lut::encode_gaze_lut(lut));
  if (!f.csv.empty()) core::write_file_atomically(f.csv, gaze_lut::gaze_lut_csv(lut));
  if (f.json) {
    print_json({{"output", f.output},
                {"eye", scene.eye.side},
                {"rotations", report.requested},
                {"samples", report.kept},
                {"triangles", lut.triangles.size()},
                {"dropped", report.dropped},
                {"seconds", report.seconds}});
    return;
  }
  std::printf("wrote %s: %s eye, %d of %d rotations, %zu triangles, %.1f s\n", f.output.c_str(),
              scene.eye.side.c_str(), report.kept, report.requested, lut.triangles.size(), report.seconds);
  for (size_t i = 0; i < report.dropped.size() && i < 5; ++i)
    std::printf("  left out: %s\n", report.dropped[i].c_str());
  if (report.dropped.size() > 5)
    std::printf("  … and %zu more (--json lists all)\n", report.dropped.size() - 5);
}

namespace {

struct GlintFlags {
  std::string headset, output;
  std::vector<std::string> overrides;
  calib::GlintLutOptions options;
  int check = 0;
  bool json = false, quiet = false;
};

void run_glint(const GlintFlags& f) {
  if (const std::string why = f.options.validate(); !why.empty()) throw InputError("lut glint: " + why);
  const sim::Scene scene = sim::load_scene_file(f.headset, f.overrides);
  core::Progress progress("lut glint", "eye positions", f.quiet);
  const auto t0 = std::chrono::steady_clock::now();
  const calib::GlintLut lut = calib::build_glint_lut(scene, gaze_lut::headset_file_hash(f.headset), f.options,
                                                     [&](int done, int total) { progress.update(done, total); });
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  core::write_file_atomically(f.output, calib::encode_glint_lut(lut));
  const calib::EyeLocation centre = calib::locate_eye(lut, lut.nodes[lut.nodes.size() / 2].features, scene);
  nlohmann::json doc = {{"output", f.output},
                        {"nodes", lut.nodes.size()},
                        {"dropped", lut.dropped},
                        {"polynomial_rms_px", centre.model_rms_px},
                        {"seconds", seconds}};
  if (f.check > 0) {
    const calib::GlintLutCheck c = calib::check_glint_lut(scene, lut, f.check);
    doc["check"] = {{"checked", c.checked},
                    {"untraceable", c.untraceable},
                    {"median_mm", c.median_mm},
                    {"max_mm", c.max_mm},
                    {"max_z_mm", c.max_z_mm}};
  }
  if (f.json) {
    print_json(doc);
    return;
  }
  std::printf("wrote %s: %zu eye positions (%zu left out), polynomial misfit %.4f px RMS, %.1f s\n",
              f.output.c_str(), lut.nodes.size(), lut.dropped.size(), centre.model_rms_px, seconds);
  if (f.check > 0)
    std::printf("held out: %d eye positions, error median %.4f mm, max %.4f mm (z %.4f mm)\n",
                doc["check"]["checked"].get<int>(), doc["check"]["median_mm"].get<double>(),
                doc["check"]["max_mm"].get<double>(), doc["check"]["max_z_mm"].get<double>());
}

struct QueryFlags {
  std::string lut, pupil, headset;
  bool json = false;
};

void run_query(const QueryFlags& f) {
  const Eigen::Vector2d p = parse_vec2(f.pupil, "--pupil-px");
  std::optional<std::uint64_t> hash;
  if (!f.headset.empty()) hash = gaze_lut::headset_file_hash(f.headset);
  const gaze_lut::GazeLutIndex index(gaze_lut::read_gaze_lut(f.lut, hash));
  const gaze_lut::GazeLutIndex::Result r = index.query(p);
  if (f.json) {
    print_json({{"pupil_px", {p.x(), p.y()}},
                {"screen_px", {r.screen_px.x(), r.screen_px.y()}},
                {"view", to_json(r.view)},
                {"inside", r.inside}});
    return;
  }
  std::printf("screen %.3f, %.3f px; view %.6f, %.6f, %.6f; %s\n", r.screen_px.x(), r.screen_px.y(),
              r.view.x(), r.view.y(), r.view.z(),
              r.inside ? "inside" : "outside the table (nearest edge value)");
}

}  // namespace

void run_lut_inspect(const LutInspectFlags& f) {
  if (f.check > 0 && f.headset.empty())
    throw InputError("--check: give --headset, the scene the table was built from");
  std::optional<std::uint64_t> hash;
  if (!f.headset.empty()) hash = gaze_lut::headset_file_hash(f.headset);
  const gaze_lut::GazeLutIndex index(gaze_lut::read_gaze_lut(f.lut, hash));
  std::optional<calib::LutCheck> check;
  if (f.check > 0)
    check = calib::check_gaze_lut(sim::load_scene_file(f.headset, f.overrides), index, f.options, f.check);
  const cv::Mat rgb = calib::draw_gaze_lut(index.lut(), check ? &*check : nullptr);
  sim::write_png_rgb8(f.output, rgb.cols, rgb.rows, bytes_of(rgb));
  nlohmann::json doc = {{"output", f.output},
                        {"samples", index.lut().samples.size()},
                        {"triangles", index.lut().triangles.size()},
                        {"sampling", index.lut().sampling}};
  if (check)
    doc["check"] = {{"held_out", check->points.size()}, {"untraceable", check->untraceable},
                    {"outside", check->outside},        {"median_deg", check->median_deg},
                    {"p95_deg", check->p95_deg},        {"max_deg", check->max_deg},
                    {"median_px", check->median_px},    {"max_px", check->max_px}};
  if (f.json) {
    print_json(doc);
    return;
  }
  std::printf("wrote %s: %zu samples, %zu triangles\n", f.output.c_str(), index.lut().samples.size(),
              index.lut().triangles.size());
  if (check)
    std::printf(
        "held out %zu rotations (%d outside the table, %d untraceable): view error median %.4f, p95 %.4f, "
        "max %.4f deg; screen error median %.3f, max %.3f px\n",
        check->points.size(), check->outside, check->untraceable, check->median_deg, check->p95_deg,
        check->max_deg, check->median_px, check->max_px);
}

namespace {

nlohmann::json vec2(const Eigen::Vector2d& v) {
  return {v.x(), v.y()};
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

void run_eval_gaze(const GazeFlags& f) {
  if (const std::string why = f.options.validate(); !why.empty()) throw InputError("eval gaze: " + why);
  if (f.baseline_lut.empty() != f.baseline_headset.empty())
    throw InputError(
        "--baseline-lut and --baseline-headset go together: the second table and its headset file");
  const sim::Scene scene = sim::load_scene_file(f.headset, f.overrides);
  const gaze_lut::GazeLutIndex lut = read_lut_for(f.lut, f.lut_headset.empty() ? f.headset : f.lut_headset);
  std::vector<const gaze_lut::GazeLutIndex*> tables = {&lut};
  std::optional<gaze_lut::GazeLutIndex> baseline;
  if (!f.baseline_lut.empty())
    tables.push_back(&baseline.emplace(read_lut_for(f.baseline_lut, f.baseline_headset)));
  core::Progress progress("eval gaze", "targets", f.quiet);
  const std::vector<calib::GazeEvaluation> all = calib::evaluate_gaze(
      scene, tables, f.options, [&](int done, int total) { progress.update(done, total); });
  const calib::GazeEvaluation& e = all.front();
  nlohmann::json targets = nlohmann::json::array();
  const calib::GazeTarget* worst = nullptr;
  for (const calib::GazeTarget& t : e.targets) {
    nlohmann::json j = {{"target_px", vec2(t.target_px)},
                        {"yaw_deg", t.rotation.yaw_deg},
                        {"pitch_deg", t.rotation.pitch_deg},
                        {"state", t.state},
                        {"pupil_px", t.pupil_px ? vec2(*t.pupil_px) : nlohmann::json()},
                        {"screen_px", t.screen_px ? vec2(*t.screen_px) : nlohmann::json()},
                        {"inside", t.inside}};
    if (t.screen_px) {
      j["screen_error_px"] = t.screen_error_px;
      j["angle_error_deg"] = t.angle_error_deg;
      if (!worst || t.angle_error_deg > worst->angle_error_deg) worst = &t;
    }
    targets.push_back(j);
  }
  nlohmann::json doc = {{"summary", summary_json(e)}, {"per_target", targets}};
  if (baseline) doc["baseline"] = {{"lut", f.baseline_lut}, {"summary", summary_json(all[1])}};
  if (!f.output.empty()) {
    std::filesystem::create_directories(f.output);
    const std::string dir = f.output + "/";
    core::write_file_atomically(dir + "gaze_eval.json", doc.dump(2) + "\n");
    const cv::Mat rgb = calib::draw_gaze_errors(e, static_cast<int>(lut.lut().screen_px[0]),
                                                static_cast<int>(lut.lut().screen_px[1]));
    sim::write_png_rgb8(dir + "gaze_error.png", rgb.cols, rgb.rows, bytes_of(rgb));
  }
  if (f.json) {
    print_json(doc);
    return;
  }
  std::printf(
      "%zu targets (%d unreachable through the lens, %d without a pupil): angular error median %.3f, p95 "
      "%.3f, max %.3f deg; screen error median %.2f, max %.2f px\n",
      e.targets.size(), e.unreachable, e.lost, e.median_deg, e.p95_deg, e.max_deg, e.median_px, e.max_px);
  if (worst)
    std::printf("largest at target (%.1f, %.1f) px, eye yaw %.2f, pitch %.2f deg: %.3f deg\n",
                worst->target_px.x(), worst->target_px.y(), worst->rotation.yaw_deg,
                worst->rotation.pitch_deg, worst->angle_error_deg);
  if (baseline)
    std::printf("baseline %s on the same frames: median %.3f, p95 %.3f, max %.3f deg\n",
                f.baseline_lut.c_str(), all[1].median_deg, all[1].p95_deg, all[1].max_deg);
  if (!f.output.empty())
    std::printf("wrote %s/gaze_eval.json and %s/gaze_error.png\n", f.output.c_str(), f.output.c_str());
}

void add_lut_commands(CLI::App& app) {
  CLI::App* lut = app.add_subcommand("lut", "Pupil-to-screen lookup tables (docs/lut-format.md)");
  lut->require_subcommand(1);

  auto build = std::make_shared<LutBuildFlags>();
  CLI::App* b = lut->add_subcommand("build", "Build a gaze LUT from a headset scene");
  b->add_option("HEADSET", build->headset, "Headset scene (hmdsim.scene/1), e.g. a calibrated headset file")
      ->required();
  b->add_option("-o,--output", build->output, "LUT file to write")->required();
  b->add_option("--eye", build->eye,
                "left or right: must be the eye the headset scene models (default: that eye)");
  b->add_option("--samples", build->options.samples, "Eye rotations to sample")->capture_default_str();
  b->add_option("--max-eccentricity-deg", build->options.max_eccentricity_deg,
                "Radius of the rotation disc (optical axis, deg)")
      ->capture_default_str();
  b->add_option("--display-wavelength-nm", build->options.display_wavelength_nm,
                "Wavelength of the display light through the lens")
      ->capture_default_str();
  b->add_option("--set", build->overrides, "Override a scene field: key.path=value (repeatable)");
  b->add_option("--csv", build->csv, "Also write the readable CSV export here");
  b->add_flag("--json", build->json, "Print the build report as JSON");
  b->callback([build] { run_lut_build(*build); });

  auto glint = std::make_shared<GlintFlags>();
  CLI::App* gl = lut->add_subcommand(
      "glint", "Build the glint LUT of calibration step 6: glint-ring centre and size over eye positions");
  gl->add_option("HEADSET", glint->headset, "Headset scene, e.g. a calibrated headset file")->required();
  gl->add_option("-o,--output", glint->output, "Glint LUT to write (hmdsim.glint-lut/1, JSON)")->required();
  gl->add_option("--half-range-xy-mm", glint->options.half_range_xy_mm,
                 "Eye-centre offsets in x and y: ±this")
      ->capture_default_str();
  gl->add_option("--half-range-z-mm", glint->options.half_range_z_mm, "Eye-centre offsets in z: ±this")
      ->capture_default_str();
  gl->add_option("--step-xy-mm", glint->options.step_xy_mm, "Grid step in x and y")->capture_default_str();
  gl->add_option("--step-z-mm", glint->options.step_z_mm, "Grid step in z")->capture_default_str();
  gl->add_option(
        "--render-spp", glint->options.render_spp,
        "Measure each node's glints on a render at this many samples per pixel (0: the exact labels)")
      ->capture_default_str();
  gl->add_option("--set", glint->overrides, "Override a scene field: key.path=value (repeatable)");
  gl->add_option("--check", glint->check,
                 "Also locate this many held-out eye positions, solved exactly, and report the errors")
      ->capture_default_str();
  gl->add_flag("--json", glint->json, "Print the build report as JSON");
  gl->add_flag("-q,--quiet", glint->quiet, "No progress on the terminal");
  gl->callback([glint] { run_glint(*glint); });

  auto query = std::make_shared<QueryFlags>();
  CLI::App* q = lut->add_subcommand("query", "Map a pupil centre to the screen through a LUT");
  q->add_option("LUT", query->lut, "LUT file")->required();
  q->add_option("--pupil-px", query->pupil, "x,y: the pupil centre in the eye-camera image")->required();
  q->add_option("--headset", query->headset, "Refuse the table unless it was built from this headset file");
  q->add_flag("--json", query->json, "Print the result as JSON");
  q->callback([query] { run_query(*query); });

  auto inspect = std::make_shared<LutInspectFlags>();
  CLI::App* i =
      lut->add_subcommand("inspect", "Draw a LUT's samples and triangles; measure its interpolation error");
  i->add_option("LUT", inspect->lut, "LUT file")->required();
  i->add_option("-o,--output", inspect->output, "PNG to write")->required();
  i->add_option("--headset", inspect->headset, "The headset scene the table was built from");
  i->add_option("--set", inspect->overrides, "The --set overrides the table was built with");
  i->add_option("--check", inspect->check, "Held-out rotations to trace and compare (needs --headset)");
  i->add_option("--max-eccentricity-deg", inspect->options.max_eccentricity_deg,
                "Disc of the held-out rotations (as built)")
      ->capture_default_str();
  i->add_option("--display-wavelength-nm", inspect->options.display_wavelength_nm, "As built")
      ->capture_default_str();
  i->add_flag("--json", inspect->json, "Print the summary as JSON");
  i->callback([inspect] { run_lut_inspect(*inspect); });

  // `hmdsim eval gaze` joins the `eval` group of the tracking commands.
  CLI::App* eval = app.get_subcommand("eval");
  auto gaze = std::make_shared<GazeFlags>();
  CLI::App* g = eval->add_subcommand(
      "gaze", "End-to-end gaze accuracy: render held-out targets, track, map through a LUT");
  g->add_option("HEADSET", gaze->headset, "Headset scene the LUT was built from")->required();
  g->add_option("--lut", gaze->lut, "LUT file (hmdsim lut build)")->required();
  g->add_option("--targets", gaze->options.targets, "At least this many display targets")
      ->capture_default_str();
  g->add_option("-o,--output", gaze->output,
                "Directory for gaze_eval.json and the error heat map gaze_error.png");
  g->add_option("--set", gaze->overrides, "Override a HEADSET field: key.path=value (repeatable)");
  g->add_option("--lut-headset", gaze->lut_headset,
                "The headset file the table was built from, when it is not HEADSET (e.g. a calibrated "
                "headset's table evaluated on the true headset)");
  g->add_option("--baseline-lut", gaze->baseline_lut,
                "A second table evaluated on the same frames (e.g. the nominal headset's)");
  g->add_option("--baseline-headset", gaze->baseline_headset,
                "The headset file the second table was built from");
  g->add_option("--spp", gaze->options.spp, "Samples per pixel of each render")->capture_default_str();
  g->add_option("--seed", gaze->options.seed, "Seed of the renders and sensor noise")->capture_default_str();
  g->add_option("--threads", gaze->options.threads, "Render threads (0: every core)")->capture_default_str();
  g->add_flag("--json", gaze->json, "Print the summary and every target as JSON");
  g->add_flag("-q,--quiet", gaze->quiet, "No progress on the terminal");
  g->callback([gaze] { run_eval_gaze(*gaze); });
}

}  // namespace hmd::app
