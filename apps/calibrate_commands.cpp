#include "calibrate_commands.hpp"

#include <filesystem>
#include <memory>
#include <string>

#include "cli_util.hpp"
#include "hmd/core/error.hpp"
#include "hmd/workflow/calibrate_all.hpp"
#include "hmd/workflow/camera_step.hpp"
#include "hmd/workflow/eye_step.hpp"
#include "hmd/workflow/headset_step.hpp"
#include "hmd/workflow/lens_holder_step.hpp"
#include "hmd/workflow/lens_ior_step.hpp"
#include "hmd/workflow/lens_profile_step.hpp"
#include "hmd/workflow/pose_steps.hpp"
#include "hmd/workflow/user_step.hpp"
#include "target_flags.hpp"

namespace hmd::app {
namespace {

void add_camera(CLI::App* calibrate) {
  struct Flags {
    workflow::CameraStepOptions job;
    TargetFlags target;
    bool no_tangential = false, no_k3 = false, json = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* c = calibrate->add_subcommand(
      "camera", "Eye-camera intrinsics and distortion from views of a flat target (Zhang + Ceres)");
  c->add_option("INPUT", f->job.inputs, "A capture directory (with capture.json) or the target's images")
      ->required();
  c->add_option("-o,--output", f->job.output, "Calibration JSON to write (its intrinsics/distortion fit a scene)");
  f->target.add(c);
  c->add_flag("--no-tangential", f->no_tangential, "Fix p1 = p2 = 0");
  c->add_flag("--no-k3", f->no_k3, "Fix k3 = 0");
  c->add_option("--overlay", f->job.overlay, "Directory for each view with found (green) and fitted (red) features");
  c->add_flag("--json", f->json, "Print the result as JSON");
  c->callback([f, c] {
    workflow::CameraStepOptions o = f->job;
    o.tangential = !f->no_tangential;
    o.k3 = !f->no_k3;
    // A capture set gives its target; images need the flags (whose defaults describe one).
    const bool set = o.inputs.size() == 1 && std::filesystem::is_directory(o.inputs[0]);
    if (TargetFlags::given(c) || !set) o.target = f->target.target();
    try {
      print_report(workflow::calibrate_camera_step(o), f->json);
    } catch (const ParameterError& e) {
      if (e.parameter() != "target") throw;
      throw InputError("--pattern/--grid/--pitch-mm/--circle-radius-mm: " + e.reason());
    }
  });
}

void add_pose(CLI::App* calibrate, bool mirror) {
  auto f = std::make_shared<WithJson<workflow::PoseStepOptions>>();
  CLI::App* c = mirror ? calibrate->add_subcommand("mirror", "The hot mirror's pose from the pattern on its coated face")
                       : calibrate->add_subcommand("camera-pose",
                                                   "The eye camera's pose in the HMD frame from the display pattern");
  c->add_option("CAPTURES", f->job.capture,
                mirror ? "A mirror capture set (directory with capture.json)"
                       : "A camera-pose capture set (directory with capture.json)")
      ->required();
  c->add_option("--camera", f->job.camera, "The camera's intrinsics (hmdsim calibrate camera -o)")->required();
  if (mirror)
    c->add_option("--camera-pose", f->job.camera_pose, "The camera's pose (hmdsim calibrate camera-pose -o)")
        ->required();
  c->add_option("-o,--output", f->job.output, mirror ? "Mirror-pose JSON to write" : "Camera-pose JSON to write");
  c->add_option("--overlay", f->job.overlay, "Directory for the frame with found (green) and fitted (red) features");
  c->add_flag("--json", f->json, "Print the result as JSON");
  c->callback([f, mirror] {
    if (mirror)
      print_report(workflow::calibrate_mirror_step(f->job), f->json);
    else
      print_report(workflow::calibrate_camera_pose_step(f->job), f->json);
  });
}

void add_ior(CLI::App* calibrate) {
  auto f = std::make_shared<WithJson<workflow::LensIorStepOptions>>();
  CLI::App* c = calibrate->add_subcommand("ior", "The lens's IOR at the captures' wavelength (analysis-by-synthesis)");
  c->add_option("CAPTURES", f->job.capture, "An ior capture set (directory with capture.json)")->required();
  c->add_option("--camera", f->job.camera, "The bench camera's intrinsics (hmdsim calibrate camera -o)")->required();
  c->add_option("--lens", f->job.lens, "The lens's geometry (hmdsim calibrate lens-profile -o, or a system file)")
      ->required();
  c->add_option("--min-ior", f->job.fit.min_ior, "Lower bound")->capture_default_str();
  c->add_option("--max-ior", f->job.fit.max_ior, "Upper bound")->capture_default_str();
  c->add_option("-o,--output", f->job.output, "IOR JSON to write (its medium fits a scene's headset.lens.medium)");
  c->add_option("--overlay", f->job.overlay,
                "Directory for each view with its measured (green) and synthesised (red, drawn 2 px out) ring edges");
  c->add_flag("--json", f->json, "Print the result as JSON");
  c->callback([f] { print_report(workflow::calibrate_lens_ior_step(f->job), f->json); });
}

void add_lens_holder(CLI::App* calibrate) {
  auto f = std::make_shared<WithJson<workflow::LensHolderStepOptions>>();
  CLI::App* c = calibrate->add_subcommand(
      "lens-holder", "The lens holder's (and lens's) pose from its reflective ring (analysis-by-synthesis)");
  c->add_option("CAPTURES", f->job.capture, "A lens-holder capture set (directory with capture.json)")->required();
  c->add_option("--nominal", f->job.nominal,
                "The headset's nominal scene: the ring's CAD geometry and the lens's nominal pose (the start)")
      ->required();
  c->add_option("--set", f->job.overrides, "Overrides of the --nominal scene");
  c->add_option("--camera", f->job.camera, "The camera's intrinsics (hmdsim calibrate camera -o)")->required();
  c->add_option("--camera-pose", f->job.camera_pose, "The camera's pose (hmdsim calibrate camera-pose -o)")
      ->required();
  c->add_option("--mirror", f->job.mirror, "The mirror's pose (hmdsim calibrate mirror -o)")->required();
  c->add_option("-o,--output", f->job.output, "Lens-holder JSON to write (calibrate headset --lens-holder)");
  c->add_option("--overlay", f->job.overlay,
                "Directory for the first frame with the edge points used (green) and the fitted ring (red)");
  c->add_flag("--json", f->json, "Print the result as JSON");
  c->callback([f] { print_report(workflow::calibrate_lens_holder_step(f->job), f->json); });
}

void add_eye(CLI::App* calibrate) {
  auto f = std::make_shared<WithJson<workflow::EyeStepOptions>>();
  CLI::App* c = calibrate->add_subcommand(
      "eye", "The eye's position and its distance to the lens from the registered frame's glints (glint LUT)");
  c->add_option("CAPTURES", f->job.capture, "An eye capture set (hmdsim capture eye)")->required();
  c->add_option("--headset", f->job.headset, "The calibrated headset the glint LUT was built from")->required();
  c->add_option("--glint-lut", f->job.glint_lut, "Glint LUT (hmdsim lut glint)")->required();
  c->add_option("--max-miss-px", f->job.max_miss_px,
                "Refuse a frame whose glint-ring centre is farther than this from the pupil centre")
      ->capture_default_str();
  c->add_option("-o,--output", f->job.output, "Eye-position JSON to write (calibrate headset --eye)");
  c->add_option("--overlay", f->job.overlay, "Directory for the registered frame with pupil and glints drawn");
  c->add_flag("--json", f->json, "Print the result as JSON");
  c->callback([f] { print_report(workflow::calibrate_eye_step(f->job), f->json); });
}

void add_gaze(CLI::App* calibrate) {
  auto f = std::make_shared<WithJson<workflow::GazeCalibrationOptions>>();
  workflow::GazeCalibrationOptions& o = f->job;
  CLI::App* c = calibrate->add_subcommand(
      "gaze", "The user's eye (kappa, cornea, rotation-centre depth, seat) from fixation frames (docs/gaze.md)");
  c->add_option("CAPTURES", o.capture, "A gaze capture set (hmdsim capture gaze, or a real one)")->required();
  c->add_option("--headset", o.headset, "The calibrated headset the frames were taken with")->required();
  c->add_option("--set", o.overrides, "Override a --headset field: key.path=value (repeatable)");
  c->add_option("-o,--output", o.output, "User file to write (hmdsim.user/1: calibrate headset --user, gaze --user)");
  c->add_option("--method", o.method, "The pupil tracker: hybrid or stengel")->capture_default_str();
  c->add_option("--fixation-sigma-deg", o.fit.fixation_sigma_deg, "1σ of a fixation's visual axis")
      ->capture_default_str();
  auto hold_conic = std::make_shared<bool>(false);
  c->add_flag("--hold-conic", *hold_conic, "Hold the anterior cornea's conic at the headset eye's (not fitted)");
  c->add_flag("--json", f->json, "Print the user file's document as JSON");
  c->callback([f, hold_conic] {
    if (*hold_conic) f->job.fit.fit_conic = false;
    print_report(workflow::calibrate_gaze_step(f->job), f->json);
  });
}

void add_all(CLI::App* calibrate) {
  auto w = std::make_shared<WithJson<workflow::CalibrateAllOptions>>();
  workflow::CalibrateAllOptions* f = &w->job;
  CLI::App* c = calibrate->add_subcommand(
      "all", "Run every step on a directory of capture sets (as capture all writes it) and write the calibrated headset");
  c->add_option("CAPTURES", f->captures,
                "camera/, camera-pose/, mirror/, lens-scan.ply, ior-*/, lens-holder/, eye/ (docs/calibration.md)")
      ->required();
  c->add_option("--nominal", f->nominal, "The headset's nominal (CAD) scene, which the results update")->required();
  c->add_option("-o,--output", f->output, "Calibrated headset to write; the steps' files go beside it (created)")
      ->required();
  c->add_option("--glint-render-spp", f->glint_render_spp,
                "The glint LUT's renders (samples per pixel; 0: exact labels, faster, biased by the glint centroids)")
      ->capture_default_str();
  c->add_flag("-q,--quiet", f->quiet, "No progress lines on stderr");
  add_json_flag(c, w->json, "report.json (the steps' lines go to stderr)");
  c->callback([w] {
    const workflow::CalibrationReport r = workflow::calibrate_all(w->job, stdout_log(w->json));
    if (w->json) print_json(r.document);
  });
}

void add_headset(CLI::App* calibrate) {
  auto w = std::make_shared<WithJson<workflow::HeadsetStepOptions>>();
  workflow::HeadsetStepOptions* f = &w->job;
  CLI::App* c = calibrate->add_subcommand(
      "headset", "Write the calibrated headset file: the nominal scene with the steps' results put in");
  c->add_option("NOMINAL", f->nominal, "The headset's nominal (CAD) scene")->required();
  c->add_option("-o,--output", f->output, "Calibrated headset scene to write")->required();
  c->add_option("--camera", f->camera, "Step 1: calibrate camera -o");
  c->add_option("--camera-pose", f->camera_pose, "Step 2: calibrate camera-pose -o");
  c->add_option("--mirror", f->mirror, "Step 2: calibrate mirror -o");
  c->add_option("--lens-profile", f->lens_profile,
                "Step 3: the report of calibrate lens-profile (its --report file; calibrate all writes lens_report.json)");
  c->add_option("--ior", f->ior, "Step 4: calibrate ior -o, at one or two wavelengths (repeat)");
  c->add_option("--eye", f->eye, "Step 6: calibrate eye -o (the eye's centre)");
  c->add_option("--lens-holder", f->lens_holder, "Step 5: calibrate lens-holder -o (its lens pose replaces the lens profile's)");
  c->add_option("--user", f->user,
                "The user calibration: calibrate gaze -o (kappa, cornea, apex distance; its eye centre replaces --eye's)");
  add_json_flag(c, w->json, "the calibrated file and the step files it was made from");
  c->callback([w] { print_report(workflow::calibrate_headset_step(w->job), w->json); });
}

void add_lens_profile(CLI::App* calibrate) {
  struct Flags : WithJson<workflow::LensProfileStepOptions> {
    bool no_conic = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* c = calibrate->add_subcommand(
      "lens-profile", "A rotationally symmetric lens and its pose from a point cloud of its two surfaces");
  workflow::LensProfileStepOptions& o = f->job;
  c->add_option("CLOUD", o.cloud, "Point cloud (.ply or .xyz), HMD frame, mm")->required();
  c->add_option("-o,--output", o.output, "Lens system file to write (hmdsim.system/1)");
  c->add_option("--terms", o.fit.asphere_terms, "Even asphere terms A4, A6, ... per surface (0-7)")->capture_default_str();
  c->add_flag("--no-conic", f->no_conic, "Fix each conic constant at 0");
  c->add_option("--outlier-um", o.fit.outlier_um, "Leave out points farther from their surface")->capture_default_str();
  c->add_option("--medium", o.fit.medium, "Lens material for the system file")->capture_default_str();
  c->add_option("--report", o.report,
                "Report JSON to write (with hmd_from_lens and the system file: calibrate headset reads it)");
  c->add_option("--truth", o.truth, "Headset scene with the true lens: report the surface error");
  c->add_option("--set", o.overrides, "Overrides of the --truth scene");
  c->add_flag("--json", f->json, "Print the result as JSON");
  c->callback([f] {
    workflow::LensProfileStepOptions job = f->job;
    job.fit.conic = !f->no_conic;
    print_report(workflow::calibrate_lens_profile_step(job), f->json);
  });
}

}  // namespace

void add_calibrate_commands(CLI::App& app) {
  CLI::App* calibrate = app.add_subcommand("calibrate", "Recover headset parameters from captures");
  calibrate->require_subcommand(1);
  add_camera(calibrate);
  add_pose(calibrate, false);
  add_pose(calibrate, true);
  add_ior(calibrate);
  add_lens_holder(calibrate);
  add_eye(calibrate);
  add_gaze(calibrate);
  add_all(calibrate);
  add_headset(calibrate);
  add_lens_profile(calibrate);
}

}  // namespace hmd::app
