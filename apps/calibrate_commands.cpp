#include "calibrate_commands.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "cli_util.hpp"
#include "hmd/calib/camera_calibration.hpp"
#include "hmd/calib/eye_image.hpp"
#include "hmd/calib/lens_profile.hpp"
#include "hmd/optics/error.hpp"
#include "hmd/sim/capture_set.hpp"
#include "hmd/sim/image_io.hpp"
#include "hmd/sim/json_reader.hpp"
#include "hmd/sim/output.hpp"
#include "hmd/sim/point_cloud.hpp"
#include "hmd/sim/scene_file.hpp"

namespace hmd::app {
namespace {

namespace fs = std::filesystem;

/// The target flags shared by `capture camera` and `calibrate camera`.
struct TargetFlags {
  std::string pattern = "circles", grid = "11x8";
  double pitch_mm = 3.5, circle_radius_mm = 1.0;

  void add(CLI::App* c) {
    c->add_option("--pattern", pattern, "checkerboard or circles (a symmetric grid of dark dots)")
        ->capture_default_str();
    c->add_option("--grid", grid, "COLUMNSxROWS: inner corners or circles along x and y")
        ->capture_default_str();
    c->add_option("--pitch-mm", pitch_mm, "Spacing of corners or circle centres, mm")->capture_default_str();
    c->add_option("--circle-radius-mm", circle_radius_mm, "Circle radius (circles only), mm")
        ->capture_default_str();
  }
  sim::PlanarTarget target() const {
    sim::PlanarTarget t;
    t.kind = sim::PlanarTarget::parse_kind(pattern);
    int columns = 0, rows = 0;
    char x = 0, extra = 0;
    if (std::sscanf(grid.c_str(), "%d%c%d%c", &columns, &x, &rows, &extra) != 3 || x != 'x')
      throw InputError("--grid: expected COLUMNSxROWS such as 9x6, got " + sim::quoted(grid));
    t.columns = columns;
    t.rows = rows;
    t.pitch = pitch_mm;
    t.circle_radius = circle_radius_mm;
    if (const std::string why = t.validate(); !why.empty()) throw InputError("--grid/--pitch-mm: " + why);
    return t;
  }
};

struct CaptureFlags {
  std::string headset, output;
  std::vector<std::string> overrides;
  TargetFlags target;
  int views = 30;
  std::uint64_t seed = 1;
  bool quiet = false;
};

void run_capture_camera(const CaptureFlags& f) {
  const sim::Scene scene = sim::load_scene_file(f.headset, f.overrides);
  const sim::PlanarTarget target = f.target.target();
  const bool show = !f.quiet && isatty(STDERR_FILENO);
  const sim::CaptureManifest m =
      sim::write_camera_captures(scene, target, f.views, f.seed, f.output, [&](int done, int total) {
        if (show) std::fprintf(stderr, "\rcapture camera: %d/%d views", done, total);
      });
  if (show) std::fprintf(stderr, "\n");
  std::printf("wrote %zu views of a %s (%.3g mm pitch) and %s\n", m.images.size(), target.describe().c_str(),
              target.pitch, m.file.c_str());
}

struct CameraFlags {
  std::vector<std::string> inputs;
  std::string output, overlay;
  TargetFlags target;
  bool no_tangential = false, no_k3 = false, json = false;
  bool target_flags_given = false;
};

/// The error of each recovered intrinsic against a capture set's truth.
nlohmann::json truth_errors(const optics::Camera& got, const nlohmann::json& truth) {
  const nlohmann::json& in = truth.at("camera").at("intrinsics");
  const nlohmann::json& d = truth.at("camera").at("distortion");
  const double fx = in.at("fx"), fy = in.at("fy"), cx = in.at("cx"), cy = in.at("cy");
  return {{"fx_percent", 100.0 * (got.fx - fx) / fx},
          {"fy_percent", 100.0 * (got.fy - fy) / fy},
          {"cx_px", got.cx - cx},
          {"cy_px", got.cy - cy},
          {"k1", got.distortion.k1 - d.at("k1").get<double>()},
          {"k2", got.distortion.k2 - d.at("k2").get<double>()},
          {"k3", got.distortion.k3 - d.at("k3").get<double>()},
          {"p1", got.distortion.p1 - d.at("p1").get<double>()},
          {"p2", got.distortion.p2 - d.at("p2").get<double>()}};
}

void draw_view(const cv::Mat& grey, const std::vector<calib::Vec2>& found,
               const std::vector<calib::Vec2>& fitted, const std::string& path) {
  cv::Mat rgb;
  cv::cvtColor(grey, rgb, cv::COLOR_GRAY2RGB);
  for (size_t k = 0; k < found.size(); ++k) {
    cv::circle(rgb, cv::Point2d(found[k].x(), found[k].y()), 4, {0, 255, 0}, 1, cv::LINE_AA);
    const cv::Point2d q(fitted[k].x(), fitted[k].y());
    cv::line(rgb, q - cv::Point2d(3, 0), q + cv::Point2d(3, 0), {255, 0, 0}, 1, cv::LINE_AA);
    cv::line(rgb, q - cv::Point2d(0, 3), q + cv::Point2d(0, 3), {255, 0, 0}, 1, cv::LINE_AA);
  }
  sim::write_png_rgb8(path, rgb.cols, rgb.rows, bytes_of(rgb));
}

void run_calibrate_camera(const CameraFlags& f) {
  // A capture set (a directory with capture.json) or images with the target flags.
  std::vector<std::string> images = f.inputs;
  sim::PlanarTarget target;
  nlohmann::json truth;
  if (f.inputs.size() == 1 && fs::is_directory(f.inputs[0])) {
    const sim::CaptureManifest m = sim::read_capture_manifest(f.inputs[0]);
    if (f.target_flags_given)
      throw InputError("--pattern/--grid/--pitch-mm/--circle-radius-mm: " + m.file +
                       " gives the target; leave these flags out for a capture set");
    if (m.step != "camera") throw InputError(m.file + ": /step: a " + m.step + " set, not a camera set");
    images = m.images;
    target = m.target;
    truth = m.truth;
  } else {
    target = f.target.target();
  }
  std::vector<std::vector<calib::Vec2>> views;
  std::vector<std::string> used;
  std::vector<cv::Mat> greys;
  nlohmann::json rejected = nlohmann::json::array();
  cv::Size size;
  for (const std::string& path : images) {
    const cv::Mat frame = calib::load_eye_image(path);
    if (size.width == 0) size = frame.size();
    if (frame.size() != size)
      throw InputError(path + ": " + std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
                       " px, but the first image is " + std::to_string(size.width) + "x" +
                       std::to_string(size.height) + " (one camera, one resolution)");
    cv::Mat grey;
    frame.convertTo(grey, CV_8U, 255.0);
    if (std::optional<std::vector<calib::Vec2>> found = calib::detect_target(grey, target)) {
      views.push_back(std::move(*found));
      used.push_back(path);
      greys.push_back(grey);
    } else {
      rejected.push_back({{"image", path}, {"reason", "the whole " + target.describe() + " was not found"}});
    }
  }
  if (views.size() < 3)
    throw InputError("calibrate camera: the " + target.describe() + " was found in " +
                     std::to_string(views.size()) + " of " + std::to_string(images.size()) +
                     " images; at least 3 are needed (check --pattern and --grid)");
  calib::CameraCalibrationOptions options;
  options.tangential = !f.no_tangential;
  options.k3 = !f.no_k3;
  const calib::CameraCalibration c = calib::calibrate_camera(views, target, size.width, size.height, options);

  nlohmann::json stddev, per_view = nlohmann::json::array();
  for (size_t i = 0; i < calib::kIntrinsicNames.size(); ++i) stddev[calib::kIntrinsicNames[i]] = c.stddev[i];
  for (size_t v = 0; v < views.size(); ++v)
    per_view.push_back({{"image", used[v]},
                        {"rms_px", c.view_rms_px[v]},
                        {"camera_from_target", sim::pose_json(c.camera_from_target[v])}});
  nlohmann::json doc = sim::camera_json(c.camera);
  doc["format"] = "hmdsim.camera-calibration/1";
  doc["stddev"] = stddev;
  doc["rms_px"] = c.rms_px;
  doc["target"] = sim::target_json(target);
  doc["views"] = per_view;
  doc["rejected"] = rejected;
  doc["iterations"] = c.iterations;
  doc["seconds"] = c.seconds;
  if (!truth.is_null()) doc["error_vs_truth"] = truth_errors(c.camera, truth);
  if (!f.overlay.empty()) {
    fs::create_directories(f.overlay);
    for (size_t v = 0; v < views.size(); ++v)
      draw_view(greys[v], views[v], calib::reproject(c.camera, c.camera_from_target[v], target),
                (fs::path(f.overlay) / fs::path(used[v]).filename()).string());
  }
  if (!f.output.empty()) sim::write_file_atomically(f.output, doc.dump(2) + "\n");
  if (f.json) {
    print_json(doc);
    return;
  }
  std::printf("%zu of %zu views used; reprojection RMS %.4f px; %d iterations, %.2f s\n", views.size(),
              images.size(), c.rms_px, c.iterations, c.seconds);
  std::printf("fx %.3f ± %.3f  fy %.3f ± %.3f  cx %.3f ± %.3f  cy %.3f ± %.3f px\n", c.camera.fx, c.stddev[0],
              c.camera.fy, c.stddev[1], c.camera.cx, c.stddev[2], c.camera.cy, c.stddev[3]);
  const optics::Distortion& d = c.camera.distortion;
  std::printf("k1 %.5f ± %.5f  k2 %.5f ± %.5f  k3 %.5f ± %.5f  p1 %.6f ± %.6f  p2 %.6f ± %.6f\n", d.k1,
              c.stddev[4], d.k2, c.stddev[5], d.k3, c.stddev[6], d.p1, c.stddev[7], d.p2, c.stddev[8]);
  if (!truth.is_null()) {
    const nlohmann::json& e = doc["error_vs_truth"];
    std::printf("vs truth: fx %+.4f %%  fy %+.4f %%  cx %+.3f px  cy %+.3f px\n",
                e["fx_percent"].get<double>(), e["fy_percent"].get<double>(), e["cx_px"].get<double>(),
                e["cy_px"].get<double>());
  }
  for (const nlohmann::json& r : rejected)
    std::printf("  not used: %s: %s\n", r["image"].get<std::string>().c_str(),
                r["reason"].get<std::string>().c_str());
  if (!f.output.empty()) std::printf("wrote %s\n", f.output.c_str());
}

struct ScanFlags {
  std::string headset, output;
  std::vector<std::string> overrides;
  sim::LensScanOptions options;
};

void run_capture_lens_scan(const ScanFlags& f) {
  const sim::Scene scene = sim::load_scene_file(f.headset, f.overrides);
  const std::vector<optics::Vec3> points = sim::scan_lens(scene.lens, f.options);
  sim::write_point_cloud(f.output, points);
  std::printf("wrote %s: %zu points on both lens surfaces (HMD frame, mm), noise %.3g um, %d holes\n",
              f.output.c_str(), points.size(), f.options.noise_um, f.options.holes);
}

struct ProfileFlags {
  std::string cloud, output, truth;
  std::vector<std::string> overrides;
  calib::LensProfileOptions options;
  bool json = false;
};

nlohmann::json surface_json(const calib::ProfileSurface& s) {
  return {{"paper_polynomial",
           {{"p0_mm", s.polynomial[0]}, {"p1", s.polynomial[1]}, {"p2_per_mm", s.polynomial[2]}}},
          {"paper_polynomial_rms_um", s.polynomial_rms_um},
          {"radius_mm", s.radius},
          {"conic", s.conic},
          {"coefficients", s.coefficients},
          {"rms_um", s.rms_um},
          {"clear_radius_mm", s.clear_radius},
          {"points", s.points}};
}

void run_calibrate_lens_profile(const ProfileFlags& f) {
  if (const std::string why = f.options.validate(); !why.empty())
    throw InputError("calibrate lens-profile: " + why);
  const calib::LensProfileFit fit = calib::fit_lens_profile(sim::read_point_cloud(f.cloud), f.options);
  const optics::Vec3 vertex = fit.hmd_from_lens.translation(), axis = fit.hmd_from_lens.linear().col(2);
  nlohmann::json doc = {{"cloud", f.cloud},
                        {"centroid_mm", to_json(fit.centroid_in_hmd)},
                        {"pca_axis", to_json(fit.pca_axis_in_hmd)},
                        {"eye_side_vertex_mm", to_json(vertex)},
                        {"axis", to_json(axis)},
                        {"thickness_mm", fit.system.surfaces[0].thickness},
                        {"eye_side", surface_json(fit.eye_side)},
                        {"display_side", surface_json(fit.display_side)},
                        {"outliers", fit.outliers},
                        {"seconds", fit.seconds}};
  if (!f.truth.empty()) {
    const sim::Scene truth = sim::load_scene_file(f.truth, f.overrides);
    const std::array<double, 2> rms = calib::surface_rms_error_um(fit, truth.lens);
    const optics::Vec3 true_axis = truth.lens.hmd_from_lens.linear().col(2);
    doc["error_vs_truth"] = {
        {"eye_side_rms_um", rms[0]},
        {"display_side_rms_um", rms[1]},
        {"vertex_mm", (vertex - truth.lens.hmd_from_lens.translation()).norm()},
        {"axis_deg", std::acos(std::clamp(axis.dot(true_axis), -1.0, 1.0)) * 180.0 / std::numbers::pi}};
  }
  if (!f.output.empty()) {
    sim::write_file_atomically(
        f.output, calib::lens_system_json(fit, "lens fitted to " + fs::path(f.cloud).filename().string()));
    doc["output"] = f.output;
  }
  if (f.json) {
    print_json(doc);
    return;
  }
  for (const auto* s : {&fit.eye_side, &fit.display_side})
    std::printf(
        "%s: R %.4f mm, k %.5f, %zu terms; %d points, RMS %.2f um (paper's quadratic profile: %.1f um)\n",
        s == &fit.eye_side ? "eye side    " : "display side", s->radius, s->conic, s->coefficients.size(),
        s->points, s->rms_um, s->polynomial_rms_um);
  std::printf(
      "thickness %.4f mm; eye-side vertex %.4f, %.4f, %.4f mm; axis %.5f, %.5f, %.5f; %d outliers; %.2f s\n",
      fit.system.surfaces[0].thickness, vertex.x(), vertex.y(), vertex.z(), axis.x(), axis.y(), axis.z(),
      fit.outliers, fit.seconds);
  if (doc.contains("error_vs_truth")) {
    const nlohmann::json& e = doc["error_vs_truth"];
    std::printf("vs truth: surface RMS %.2f / %.2f um, vertex %.4f mm, axis %.4f deg\n",
                e["eye_side_rms_um"].get<double>(), e["display_side_rms_um"].get<double>(),
                e["vertex_mm"].get<double>(), e["axis_deg"].get<double>());
  }
  if (!f.output.empty()) std::printf("wrote %s\n", f.output.c_str());
}

}  // namespace

void add_calibrate_commands(CLI::App& app) {
  CLI::App* capture = app.add_subcommand("capture", "Render a calibration capture set from a headset scene");
  capture->require_subcommand(1);
  auto cap = std::make_shared<CaptureFlags>();
  CLI::App* cc = capture->add_subcommand(
      "camera", "Views of a flat target straight in front of the eye camera (intrinsics calibration)");
  cc->add_option("HEADSET", cap->headset, "Headset scene: its eye camera, sensor and wavelength")->required();
  cc->add_option("-o,--output", cap->output, "Directory for view_NN.png and capture.json (created)")
      ->required();
  cc->add_option("--set", cap->overrides, "Override a scene field: key.path=value (repeatable)");
  cc->add_option("--views", cap->views, "Number of target poses")->capture_default_str();
  cc->add_option("--seed", cap->seed, "Seed of the poses and the sensor noise")->capture_default_str();
  cap->target.add(cc);
  cc->add_flag("-q,--quiet", cap->quiet, "No progress on the terminal");
  cc->callback([cap] { run_capture_camera(*cap); });

  auto scan = std::make_shared<ScanFlags>();
  CLI::App* ls = capture->add_subcommand(
      "lens-scan",
      "A point cloud of both lens surfaces, as a multi-view reconstruction of the inked lens gives");
  ls->add_option("HEADSET", scan->headset, "Headset scene: its lens and the lens pose")->required();
  ls->add_option("-o,--output", scan->output, "Point cloud to write (.ply or .xyz), HMD frame, mm")
      ->required();
  ls->add_option("--set", scan->overrides, "Override a scene field: key.path=value (repeatable)");
  ls->add_option("--points", scan->options.points, "Points over both surfaces, before holes")
      ->capture_default_str();
  ls->add_option("--noise-um", scan->options.noise_um, "Gaussian noise on each coordinate, 1 sigma")
      ->capture_default_str();
  ls->add_option("--holes", scan->options.holes, "Discs without points")->capture_default_str();
  ls->add_option("--hole-radius-mm", scan->options.hole_radius_mm, "Their radius")->capture_default_str();
  ls->add_option("--seed", scan->options.seed, "Seed of the points, noise and holes")->capture_default_str();
  ls->callback([scan] { run_capture_lens_scan(*scan); });

  CLI::App* calibrate = app.add_subcommand("calibrate", "Recover headset parameters from captures");
  calibrate->require_subcommand(1);
  auto cam = std::make_shared<CameraFlags>();
  CLI::App* c = calibrate->add_subcommand(
      "camera", "Eye-camera intrinsics and distortion from views of a flat target (Zhang + Ceres)");
  c->add_option("INPUT", cam->inputs, "A capture directory (with capture.json) or the target's images")
      ->required();
  c->add_option("-o,--output", cam->output,
                "Calibration JSON to write (its intrinsics/distortion fit a scene)");
  cam->target.add(c);
  c->add_flag("--no-tangential", cam->no_tangential, "Fix p1 = p2 = 0");
  c->add_flag("--no-k3", cam->no_k3, "Fix k3 = 0");
  c->add_option("--overlay", cam->overlay,
                "Directory for each view with found (green) and fitted (red) features");
  c->add_flag("--json", cam->json, "Print the result as JSON");
  auto profile = std::make_shared<ProfileFlags>();
  CLI::App* lp = calibrate->add_subcommand(
      "lens-profile", "A rotationally symmetric lens and its pose from a point cloud of its two surfaces");
  lp->add_option("CLOUD", profile->cloud, "Point cloud (.ply or .xyz), HMD frame, mm")->required();
  lp->add_option("-o,--output", profile->output, "Lens system file to write (hmdsim.system/1)");
  lp->add_option("--terms", profile->options.asphere_terms,
                 "Even asphere terms A4, A6, ... per surface (0-7)")
      ->capture_default_str();
  lp->add_flag("!--no-conic", profile->options.conic, "Fix each conic constant at 0");
  lp->add_option("--outlier-um", profile->options.outlier_um, "Leave out points farther from their surface")
      ->capture_default_str();
  lp->add_option("--medium", profile->options.medium, "Lens material for the system file")
      ->capture_default_str();
  lp->add_option("--truth", profile->truth, "Headset scene with the true lens: report the surface error");
  lp->add_option("--set", profile->overrides, "Overrides of the --truth scene");
  lp->add_flag("--json", profile->json, "Print the result as JSON");
  lp->callback([profile] { run_calibrate_lens_profile(*profile); });

  c->callback([cam, c] {
    for (const char* flag : {"--pattern", "--grid", "--pitch-mm", "--circle-radius-mm"})
      cam->target_flags_given = cam->target_flags_given || c->count(flag) > 0;
    run_calibrate_camera(*cam);
  });
}

}  // namespace hmd::app
