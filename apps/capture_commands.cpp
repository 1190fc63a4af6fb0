#include "capture_commands.hpp"

#include <memory>
#include <string>

#include "cli_util.hpp"
#include "hmd/workflow/capture.hpp"
#include "hmd/workflow/eye_step.hpp"
#include "hmd/workflow/user_step.hpp"
#include "target_flags.hpp"

namespace hmd::app {
namespace {

/// HEADSET, -o, --set and --seed, the options every capture has.
void add_scene(CLI::App* c, workflow::CaptureScene& s, const std::string& headset, const std::string& output,
               const std::string& seed) {
  c->add_option("HEADSET", s.headset, headset)->required();
  c->add_option("-o,--output", s.output, output)->required();
  c->add_option("--set", s.overrides, "Override a scene field: key.path=value (repeatable)");
  c->add_option("--seed", s.seed, seed)->capture_default_str();
}

void add_camera(CLI::App* capture) {
  struct Flags {
    workflow::CaptureScene scene;
    TargetFlags target;
    int views = 30;
    bool quiet = false, json = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* c = capture->add_subcommand(
      "camera", "Views of a flat target straight in front of the eye camera (intrinsics calibration)");
  add_scene(c, f->scene, "Headset scene: its eye camera, sensor and wavelength",
            "Directory for view_NN.png and capture.json (created)", "Seed of the poses and the sensor noise");
  c->add_option("--views", f->views, "Number of target poses")->capture_default_str();
  f->target.add(c);
  c->add_flag("-q,--quiet", f->quiet, "No progress lines on stderr");
  add_json_flag(c, f->json, "the set's summary");
  c->callback([f] { print_report(workflow::capture_camera_step(f->scene, f->target.target(), f->views, f->quiet), f->json); });
}

void add_placed(CLI::App* capture, const std::string& step) {
  struct Flags {
    workflow::CaptureScene scene;
    TargetFlags target;
    int frames = 3;
    bool json = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* c = capture->add_subcommand(
      step, step == "mirror" ? "The calibrated camera's view of a pattern fixed on the hot mirror's coated face"
                             : "The camera's view of a pattern fixed on the display, the hot mirror taken out");
  add_scene(c, f->scene, "Headset scene (its true camera and mirror poses)",
            "Directory for frame_NN.png and capture.json (created)", "Seed of the sensor noise");
  c->add_option("--frames", f->frames, "Frames of the static view (each with its own noise)")->capture_default_str();
  f->target.add(c);
  add_json_flag(c, f->json, "the set's summary");
  c->callback([f, step] {
    print_report(workflow::capture_placed_step(f->scene, f->target.target(true), step, f->frames), f->json);
  });
}

void add_all(CLI::App* capture) {
  auto f = std::make_shared<WithJson<workflow::CaptureAllOptions>>();
  CLI::App* c = capture->add_subcommand("all", "Every calibration capture set of a headset, in calibrate all's layout");
  add_scene(c, f->job.scene, "Headset scene (the truth)", "Directory to fill (created)", "Seed of every capture");
  c->add_option("--visible-nm", f->job.visible_nm, "The second IOR wavelength (the first is the scene's)")
      ->capture_default_str();
  c->add_flag("-q,--quiet", f->job.quiet, "No progress lines on stderr");
  add_json_flag(c, f->json, "every set's summary (the sets' lines go to stderr)");
  c->callback([f] { print_report(workflow::capture_all(f->job, stdout_log(f->json)), f->json); });
}

void add_ior(CLI::App* capture) {
  struct Flags {
    workflow::CaptureScene scene;
    std::string distances = "20,35,50";
    double wavelength_nm = 830.0, camera_distance_mm = 60.0;
    bool json = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* c = capture->add_subcommand(
      "ior", "Views of a 50 mm ring pattern through the headset's lens at known distances (IOR step)");
  add_scene(c, f->scene, "Headset scene: its lens (with its true medium) and eye camera",
            "Directory for distance_NN.png and capture.json (created)", "Seed of the sensor noise");
  c->add_option("--wavelength-nm", f->wavelength_nm, "Wavelength of the light and camera")->capture_default_str();
  c->add_option("--distances-mm", f->distances, "Pattern distances behind the lens, comma-separated")
      ->capture_default_str();
  c->add_option("--camera-distance-mm", f->camera_distance_mm, "Camera centre to the lens's first vertex")
      ->capture_default_str();
  add_json_flag(c, f->json, "the set's summary");
  c->callback([f] {
    print_report(workflow::capture_ior_step(f->scene, f->wavelength_nm, parse_positive_list(f->distances, "--distances-mm"),
                                            f->camera_distance_mm),
                 f->json);
  });
}

void add_lens_holder(CLI::App* capture) {
  struct Flags {
    workflow::CaptureScene scene;
    int frames = 1, spp = 16;
    bool json = false, quiet = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* c = capture->add_subcommand(
      "lens-holder", "The eye camera's view of the lens holder's reflective ring, only the ring lights on");
  add_scene(c, f->scene, "Headset scene (its true lens pose)", "Directory for frame_NN.png and capture.json (created)",
            "Seed of the sampling and the sensor noise");
  c->add_option("--frames", f->frames, "Frames (each with its own noise)")->capture_default_str();
  c->add_option("--spp", f->spp, "Samples per pixel of the render")->capture_default_str();
  c->add_flag("-q,--quiet", f->quiet, "No progress lines on stderr");
  add_json_flag(c, f->json, "the set's summary");
  c->callback([f] { print_report(workflow::capture_lens_holder_step(f->scene, f->frames, f->spp, f->quiet), f->json); });
}

void add_eye(CLI::App* capture) {
  auto w = std::make_shared<WithJson<workflow::EyeCaptureOptions>>();
  workflow::EyeCaptureOptions* f = &w->job;
  CLI::App* c = capture->add_subcommand(
      "eye", "The glint-guided registration loop of step 6, simulated: rendered frames of the eye following the marker");
  c->add_option("HEADSET", f->headset, "Headset scene (the truth: its eye position)")->required();
  c->add_option("-o,--output", f->output, "Directory for step_NN.png and capture.json (created)")->required();
  c->add_option("--set", f->overrides, "Override a scene field of the truth: key.path=value (repeatable)");
  c->add_option("--model", f->model,
                "The headset model the loop's controller uses (marker step, lens mask); default: HEADSET without "
                "the --set overrides");
  c->add_option("--alpha", f->registration.alpha, "α of the marker step")->capture_default_str();
  c->add_option("--tolerance-px", f->registration.tolerance_px, "Converged when |c_g − c_p| is below this")
      ->capture_default_str();
  c->add_option("--max-iterations", f->registration.max_iterations, "Frames at most")->capture_default_str();
  c->add_option("--spp", f->spp, "Samples per pixel of each render")->capture_default_str();
  c->add_option("--seed", f->seed, "Seed of the sampling and the sensor noise")->capture_default_str();
  c->add_flag("-q,--quiet", f->quiet, "No progress lines on stderr");
  add_json_flag(c, w->json, "the set's summary");
  c->callback([w] {
    const workflow::EyeCaptureReport r = workflow::capture_eye_step(w->job);
    print_report(r, w->json);
    workflow::require_converged(r);
  });
}

void add_gaze(CLI::App* capture) {
  auto w = std::make_shared<WithJson<workflow::GazeCaptureOptions>>();
  workflow::GazeCaptureOptions* f = &w->job;
  CLI::App* c = capture->add_subcommand(
      "gaze", "The user calibration's frames, simulated: the user fixating targets on the display (docs/gaze.md)");
  c->add_option("HEADSET", f->headset, "Headset scene (the truth: the user's eye is its eye)")->required();
  c->add_option("-o,--output", f->output, "Directory for fixation_NN.png and capture.json (created)")->required();
  c->add_option("--set", f->overrides, "Override a scene field of the truth: key.path=value (repeatable)");
  const std::function<void()> draw_user = add_draw_user(c, f->draw_user);
  c->add_option("--targets", f->targets, "Fixation targets: 5 (centre and corners) or a square, 4 … 25")
      ->capture_default_str();
  c->add_option("--spread-deg", f->spread_deg, "The targets' gaze range: ± this yaw and pitch")->capture_default_str();
  c->add_option("--spp", f->spp, "Samples per pixel of each render")->capture_default_str();
  c->add_option("--seed", f->seed, "Seed of the sampling and the sensor noise")->capture_default_str();
  c->add_flag("-q,--quiet", f->quiet, "No progress lines on stderr");
  add_json_flag(c, w->json, "the set's summary");
  c->callback([w, draw_user] {
    draw_user();
    print_report(workflow::capture_gaze_step(w->job), w->json);
  });
}

void add_lens_scan(CLI::App* capture) {
  struct Flags {
    workflow::CaptureScene scene;
    sim::LensScanOptions options;
    bool json = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* c = capture->add_subcommand(
      "lens-scan", "A point cloud of both lens surfaces, as a multi-view reconstruction of the inked lens gives");
  c->add_option("HEADSET", f->scene.headset, "Headset scene: its lens and the lens pose")->required();
  c->add_option("-o,--output", f->scene.output, "Point cloud to write (.ply or .xyz), HMD frame, mm")->required();
  c->add_option("--set", f->scene.overrides, "Override a scene field: key.path=value (repeatable)");
  c->add_option("--points", f->options.points, "Points over both surfaces, before holes")->capture_default_str();
  c->add_option("--noise-um", f->options.noise_um, "Gaussian noise on each coordinate, 1 sigma")->capture_default_str();
  c->add_option("--holes", f->options.holes, "Discs without points")->capture_default_str();
  c->add_option("--hole-radius-mm", f->options.hole_radius_mm, "Their radius")->capture_default_str();
  c->add_option("--seed", f->options.seed, "Seed of the points, noise and holes")->capture_default_str();
  add_json_flag(c, f->json, "the scan's summary");
  c->callback([f] { print_report(workflow::capture_lens_scan_step(f->scene, f->options), f->json); });
}

}  // namespace

void add_capture_commands(CLI::App& app) {
  CLI::App* capture = app.add_subcommand("capture", "Render a calibration capture set from a headset scene");
  capture->require_subcommand(1);
  add_camera(capture);
  add_placed(capture, "camera-pose");
  add_placed(capture, "mirror");
  add_all(capture);
  add_ior(capture);
  add_lens_holder(capture);
  add_eye(capture);
  add_gaze(capture);
  add_lens_scan(capture);
}

}  // namespace hmd::app
