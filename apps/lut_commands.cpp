#include "lut_commands.hpp"

#include <cstdio>
#include <memory>
#include <optional>

#include "cli_util.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/text.hpp"
#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/sim/capture_set.hpp"
#include "hmd/tracking/pupil.hpp"
#include "hmd/workflow/lut_jobs.hpp"

namespace hmd::app {
namespace {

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
                {"view", sim::vec3_json(r.view)},
                {"inside", r.inside}});
    return;
  }
  std::printf("screen %.3f, %.3f px; view %.6f, %.6f, %.6f; %s\n", r.screen_px.x(), r.screen_px.y(),
              r.view.x(), r.view.y(), r.view.z(),
              r.inside ? "inside" : "outside the table (nearest edge value)");
}

}  // namespace

void add_lut_commands(CLI::App& app) {
  CLI::App* lut = app.add_subcommand("lut", "Pupil-to-screen lookup tables (docs/lut-format.md)");
  lut->require_subcommand(1);

  auto build = std::make_shared<WithJson<workflow::LutBuildJob>>();
  CLI::App* b = lut->add_subcommand("build", "Build a gaze LUT from a headset scene");
  b->add_option("HEADSET", build->job.headset,
                "Headset scene (hmdsim.scene/1), e.g. a calibrated headset file")
      ->required();
  b->add_option("-o,--output", build->job.output, "LUT file to write")->required();
  b->add_option("--eye", build->job.eye,
                "left or right: must be the eye the headset scene models (default: that eye)");
  b->add_option("--samples", build->job.options.samples, "Eye rotations to sample")->capture_default_str();
  b->add_option("--max-eccentricity-deg", build->job.options.max_eccentricity_deg,
                "Radius of the rotation disc (optical axis, deg)")
      ->capture_default_str();
  b->add_option("--display-wavelength-nm", build->job.options.display_wavelength_nm,
                "Wavelength of the display light through the lens")
      ->capture_default_str();
  b->add_option("--set", build->job.overrides, "Override a scene field: key.path=value (repeatable)");
  b->add_option("--csv", build->job.csv, "Also write the readable CSV export here");
  b->add_flag("--json", build->json, "Print the build report as JSON");
  b->callback([build] { print_report(workflow::build_gaze_lut_job(build->job), build->json); });

  auto glint = std::make_shared<WithJson<workflow::GlintLutJob>>();
  CLI::App* gl = lut->add_subcommand(
      "glint", "Build the glint LUT of calibration step 6: glint-ring centre and size over eye positions");
  gl->add_option("HEADSET", glint->job.headset, "Headset scene, e.g. a calibrated headset file")->required();
  gl->add_option("-o,--output", glint->job.output, "Glint LUT to write (hmdsim.glint-lut/1, JSON)")
      ->required();
  gl->add_option("--half-range-xy-mm", glint->job.options.half_range_xy_mm,
                 "Eye-centre offsets in x and y: ±this")
      ->capture_default_str();
  gl->add_option("--half-range-z-mm", glint->job.options.half_range_z_mm, "Eye-centre offsets in z: ±this")
      ->capture_default_str();
  gl->add_option("--step-xy-mm", glint->job.options.step_xy_mm, "Grid step in x and y")
      ->capture_default_str();
  gl->add_option("--step-z-mm", glint->job.options.step_z_mm, "Grid step in z")->capture_default_str();
  gl->add_option(
        "--render-spp", glint->job.options.render_spp,
        "Measure each node's glints on a render at this many samples per pixel (0: the exact labels)")
      ->capture_default_str();
  gl->add_option("--set", glint->job.overrides, "Override a scene field: key.path=value (repeatable)");
  gl->add_option("--check", glint->job.check,
                 "Also locate this many held-out eye positions, solved exactly, and report the errors")
      ->capture_default_str();
  gl->add_flag("--json", glint->json, "Print the build report as JSON");
  gl->add_flag("-q,--quiet", glint->job.quiet, "No progress lines on stderr");
  gl->callback([glint] { print_report(workflow::build_glint_lut_job(glint->job), glint->json); });

  auto query = std::make_shared<QueryFlags>();
  CLI::App* q = lut->add_subcommand("query", "Map a pupil centre to the screen through a LUT");
  q->add_option("LUT", query->lut, "LUT file")->required();
  q->add_option("--pupil-px", query->pupil, "x,y: the pupil centre in the eye-camera image")->required();
  q->add_option("--headset", query->headset, "Refuse the table unless it was built from this headset file");
  q->add_flag("--json", query->json, "Print the result as JSON");
  q->callback([query] { run_query(*query); });

  auto inspect = std::make_shared<WithJson<workflow::LutInspectJob>>();
  CLI::App* i =
      lut->add_subcommand("inspect", "Draw a LUT's samples and triangles; measure its interpolation error");
  i->add_option("LUT", inspect->job.lut, "LUT file")->required();
  i->add_option("-o,--output", inspect->job.output, "PNG to write")->required();
  i->add_option("--headset", inspect->job.headset, "The headset scene the table was built from");
  i->add_option("--set", inspect->job.overrides, "The --set overrides the table was built with");
  i->add_option("--check", inspect->job.check, "Held-out rotations to trace and compare (needs --headset)");
  i->add_option("--max-eccentricity-deg", inspect->job.options.max_eccentricity_deg,
                "Disc of the held-out rotations (as built)")
      ->capture_default_str();
  i->add_option("--display-wavelength-nm", inspect->job.options.display_wavelength_nm, "As built")
      ->capture_default_str();
  i->add_flag("--json", inspect->json, "Print the summary as JSON");
  i->callback([inspect] { print_report(workflow::inspect_gaze_lut_job(inspect->job), inspect->json); });

  // `hmdsim eval gaze` joins the `eval` group of the tracking commands.
  CLI::App* eval = app.get_subcommand("eval");
  auto gaze = std::make_shared<WithJson<workflow::GazeEvalJob>>();
  CLI::App* g = eval->add_subcommand(
      "gaze", "End-to-end gaze accuracy: render held-out targets, track, map through a LUT");
  g->add_option("HEADSET", gaze->job.headset, "Headset scene the LUT was built from")->required();
  g->add_option("--lut", gaze->job.lut, "LUT file (hmdsim lut build)")->required();
  g->add_option("--targets", gaze->job.options.targets, "At least this many display targets")
      ->capture_default_str();
  g->add_option("-o,--output", gaze->job.output,
                "Directory for gaze_eval.json and the error heat map gaze_error.png");
  g->add_option("--set", gaze->job.overrides, "Override a HEADSET field: key.path=value (repeatable)");
  g->add_option("--lut-headset", gaze->job.lut_headset,
                "The headset file the table was built from, when it is not HEADSET (e.g. a calibrated "
                "headset's table evaluated on the true headset)");
  g->add_option("--baseline-lut", gaze->job.baseline_lut,
                "A second table evaluated on the same frames (e.g. the nominal headset's)");
  g->add_option("--baseline-headset", gaze->job.baseline_headset,
                "The headset file the second table was built from");
  g->add_option("--spp", gaze->job.options.spp, "Samples per pixel of each render")->capture_default_str();
  g->add_option("--seed", gaze->job.options.seed, "Seed of the renders and sensor noise")
      ->capture_default_str();
  g->add_option("--threads", gaze->job.options.threads, "Render threads (0: every core)")
      ->capture_default_str();
  auto method = std::make_shared<std::string>("stengel");
  g->add_option("--method", *method,
                "The pupil tracker: stengel (the paper's, the gaze chain's) or hybrid (the default for real frames)")
      ->capture_default_str();
  auto slip = std::make_shared<std::string>();
  g->add_option("--slip", *slip,
                "The headset moved on the head after calibration: dx,dy,dz mm [,yaw,pitch deg] (the frames "
                "are rendered from the slipped headset; the table and the model stay)");
  g->add_flag(
      "--model-gaze", gaze->job.model_gaze,
      "Also the model-based gaze (eye pose from the pupil and the glints through the table's headset) on "
      "the same frames");
  auto ablation = std::make_shared<std::string>();
  g->add_option("--model-ablation", *ablation,
                "With --model-gaze: leave the headset lens (lens) or the cornea's refraction of the pupil (cornea) "
                "out of the model, to see what it is worth");
  const std::function<void()> draw_user = add_draw_user(g, gaze->job.draw_user);
  g->add_flag("--json", gaze->json, "Print the summary and every target as JSON");
  g->add_flag("-q,--quiet", gaze->job.quiet, "No progress lines on stderr");
  g->callback([gaze, slip, ablation, draw_user, method] {
    draw_user();
    const std::optional<tracking::TrackMethod> m = tracking::parse_track_method(*method);
    if (!m || (*m != tracking::TrackMethod::kStengel && *m != tracking::TrackMethod::kHybrid))
      throw ParameterError("method", "expected stengel or hybrid, got " + core::quoted(*method));
    gaze->job.options.tracker = *m;
    if (!slip->empty()) gaze->job.options.slip = parse_slip(*slip, "--slip");
    if (!ablation->empty()) {
      if (*ablation != "lens" && *ablation != "cornea")
        throw ParameterError("model_ablation", "expected lens or cornea, got " + core::quoted(*ablation));
      if (!gaze->job.model_gaze) throw ParameterError("model_ablation", "is for --model-gaze");
      (*ablation == "lens" ? gaze->job.model.through_lens : gaze->job.model.corneal_refraction) = false;
    }
    print_report(workflow::evaluate_gaze_job(gaze->job), gaze->json);
  });
}

}  // namespace hmd::app
