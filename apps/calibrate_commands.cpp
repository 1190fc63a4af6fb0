#include "calibrate_commands.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "cli_util.hpp"
#include "hmd/calib/camera_calibration.hpp"
#include "hmd/calib/eye_image.hpp"
#include "hmd/calib/eye_position.hpp"
#include "hmd/calib/gaze_eval.hpp"
#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/calib/headset_pose.hpp"
#include "hmd/calib/lens_holder.hpp"
#include "hmd/calib/lens_ior.hpp"
#include "hmd/calib/lens_profile.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/progress.hpp"
#include "hmd/sim/calibrated_scene.hpp"
#include "hmd/sim/capture_set.hpp"
#include "hmd/sim/image_io.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/sim/point_cloud.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/system_file.hpp"

namespace hmd::app {
namespace {

namespace fs = std::filesystem;

/// The target flags of the capture and calibrate commands. A pitch or radius of 0 takes the step's
/// default: 3.5 mm and 1 mm for the camera step; for camera-pose and mirror, a pitch that makes the
/// board span half the image, and a radius of 0.28 pitch.
struct TargetFlags {
  std::string pattern = "circles", grid = "11x8";
  double pitch_mm = 0.0, circle_radius_mm = 0.0;

  void add(CLI::App* c) {
    c->add_option("--pattern", pattern, "checkerboard or circles (a symmetric grid of dark dots)")
        ->capture_default_str();
    c->add_option("--grid", grid, "COLUMNSxROWS: inner corners or circles along x and y")
        ->capture_default_str();
    c->add_option("--pitch-mm", pitch_mm,
                  "Spacing of corners or circle centres, mm (default: 3.5 for camera, fitted to the view for "
                  "camera-pose and mirror)");
    c->add_option(
        "--circle-radius-mm", circle_radius_mm,
        "Circle radius (circles only), mm (default: 1 for camera at 3.5 mm pitch, else 0.28 pitch)");
  }
  /// `placed`: for camera-pose and mirror, where 0 stays 0 for the capture to choose.
  sim::PlanarTarget target(bool placed = false) const {
    sim::PlanarTarget t;
    t.kind = sim::PlanarTarget::parse_kind(pattern);
    int columns = 0, rows = 0;
    char x = 0, extra = 0;
    if (std::sscanf(grid.c_str(), "%d%c%d%c", &columns, &x, &rows, &extra) != 3 || x != 'x')
      throw InputError("--grid: expected COLUMNSxROWS such as 9x6, got " + core::quoted(grid));
    if (pitch_mm < 0.0 || circle_radius_mm < 0.0)
      throw InputError("--pitch-mm/--circle-radius-mm: must be > 0");
    t.columns = columns;
    t.rows = rows;
    t.pitch = pitch_mm;
    t.circle_radius = circle_radius_mm;
    if (placed && t.pitch == 0.0) return t;
    if (t.pitch == 0.0) {
      t.pitch = 3.5;
      if (t.circle_radius == 0.0) t.circle_radius = 1.0;
    }
    if (t.circle_radius == 0.0) t.circle_radius = 0.28 * t.pitch;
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
  core::Progress progress("capture camera", "views", f.quiet);
  const sim::CaptureManifest m = sim::write_camera_captures(
      scene, target, f.views, f.seed, f.output, [&](int done, int total) { progress.update(done, total); });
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

/// The target's features in each image that shows all of it; the rest are listed with the reason.
struct Detections {
  std::vector<std::vector<calib::Vec2>> views;
  std::vector<std::string> used;
  std::vector<cv::Mat> greys;
  nlohmann::json rejected = nlohmann::json::array();
  cv::Size size;
};

Detections detect_in_images(const std::vector<std::string>& images, const sim::PlanarTarget& target,
                            std::optional<cv::Size> expected = std::nullopt) {
  Detections d;
  for (const std::string& path : images) {
    const cv::Mat frame = calib::load_eye_image(path);
    if (d.size.width == 0) d.size = expected.value_or(frame.size());
    if (frame.size() != d.size)
      throw InputError(path + ": " + std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
                       " px, but " + (expected ? "the calibrated camera's" : "the first image's") +
                       " resolution is " + std::to_string(d.size.width) + "x" +
                       std::to_string(d.size.height));
    cv::Mat grey;
    frame.convertTo(grey, CV_8U, 255.0);
    if (std::optional<std::vector<calib::Vec2>> found = calib::detect_target(grey, target)) {
      d.views.push_back(std::move(*found));
      d.used.push_back(path);
      d.greys.push_back(grey);
    } else {
      d.rejected.push_back(
          {{"image", path}, {"reason", "the whole " + target.describe() + " was not found"}});
    }
  }
  return d;
}

/// A capture set of the given step (camera-pose or mirror), checked.
sim::CaptureManifest placed_set(const std::string& dir, const std::string& step) {
  const sim::CaptureManifest m = sim::read_capture_manifest(dir);
  if (m.step != step) throw InputError(m.file + ": /step: a " + m.step + " set, not a " + step + " set");
  return m;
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
  const Detections det = detect_in_images(images, target);
  if (det.views.size() < 3)
    throw InputError("calibrate camera: the " + target.describe() + " was found in " +
                     std::to_string(det.views.size()) + " of " + std::to_string(images.size()) +
                     " images; at least 3 are needed (check --pattern and --grid)");
  const std::vector<std::vector<calib::Vec2>>& views = det.views;
  const std::vector<std::string>& used = det.used;
  const std::vector<cv::Mat>& greys = det.greys;
  const nlohmann::json& rejected = det.rejected;
  const cv::Size size = det.size;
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
  doc["covariance"] = std::vector<double>(c.covariance.data(), c.covariance.data() + 81);  // symmetric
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
  if (emit_document(doc, f.output, f.json)) return;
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
  std::string cloud, output, truth, report;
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
  nlohmann::json doc = {{"format", "hmdsim.lens-profile/1"},
                        {"cloud", f.cloud},
                        {"hmd_from_lens", sim::pose_json(fit.hmd_from_lens)},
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
    core::write_file_atomically(
        f.output, calib::lens_system_json(fit, "lens fitted to " + fs::path(f.cloud).filename().string()));
    doc["output"] = f.output;
  }
  if (!f.report.empty()) {
    if (f.output.empty()) throw InputError("--report: give -o too (the report names the lens system file)");
    // The system file as seen from the report's directory, so the pair can move together.
    doc["system_file"] =
        fs::relative(fs::absolute(f.output), fs::absolute(fs::path(f.report).parent_path())).generic_string();
    core::write_file_atomically(f.report, doc.dump(2) + "\n");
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

struct PlacedCaptureFlags {
  std::string headset, output;
  std::vector<std::string> overrides;
  TargetFlags target;
  int frames = 3;
  std::uint64_t seed = 1;
};

void run_capture_placed(const PlacedCaptureFlags& f, const std::string& step) {
  const sim::Scene scene = sim::load_scene_file(f.headset, f.overrides);
  const sim::CaptureManifest m =
      sim::write_placed_target_captures(scene, f.target.target(true), step, f.frames, f.seed, f.output);
  std::printf("wrote %zu frames of a %s (%.3g mm pitch) on the %s and %s\n", m.images.size(),
              m.target.describe().c_str(), m.target.pitch, step == "mirror" ? "mirror" : "display",
              m.file.c_str());
}

struct PoseFlags {
  std::string capture, camera, camera_pose, output, overlay;
  bool json = false;
};

/// The first used frame with its found (green) and fitted (red) features, in `dir`.
void draw_pose_fit(const std::string& dir, const Detections& det, const optics::Camera& camera,
                   const calib::TargetPose& fit, const sim::PlanarTarget& target) {
  if (dir.empty()) return;
  fs::create_directories(dir);
  draw_view(det.greys[0], det.views[0], calib::reproject(camera, fit.camera_from_target, target),
            (fs::path(dir) / fs::path(det.used[0]).filename()).string());
}

/// Rotation angle (deg) between two rotations.
double angle_between_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180.0 / std::numbers::pi;
}

void run_calibrate_camera_pose(const PoseFlags& f) {
  calib::Mat9 intrinsics_cov;
  const optics::Camera camera = sim::read_camera_calibration(f.camera, &intrinsics_cov);
  const sim::CaptureManifest m = placed_set(f.capture, "camera-pose");
  const Detections det = detect_in_images(m.images, m.target, cv::Size(camera.width, camera.height));
  if (det.views.empty())
    throw InputError("calibrate camera-pose: the " + m.target.describe() + " was found in none of the " +
                     std::to_string(m.images.size()) + " frames");
  const calib::CameraPose pose =
      calib::camera_pose_from_display(camera, det.views, m.target, m.target_placement, intrinsics_cov);
  draw_pose_fit(f.overlay, det, camera, pose.fit, m.target);
  const optics::Pose& p = pose.hmd_from_camera;
  std::vector<double> cov(pose.covariance.data(), pose.covariance.data() + 36);  // symmetric: either order
  // The scene's camera keys: look 40 mm along the axis; up is the image's −y.
  nlohmann::json doc = {{"format", "hmdsim.camera-pose/1"},
                        {"hmd_from_camera", sim::pose_json(p)},
                        {"covariance", cov},
                        {"position_sd_mm", to_json(pose.position_sd_mm)},
                        {"rotation_sd_deg", to_json(pose.rotation_sd_deg)},
                        {"scene_camera",
                         {{"position_mm", to_json(p.translation())},
                          {"look_at_mm", to_json(p.translation() + 40.0 * p.linear().col(2))},
                          {"up", to_json(-p.linear().col(1))}}},
                        {"rms_px", pose.fit.rms_px},
                        {"frames_used", det.views.size()},
                        {"rejected", det.rejected}};
  if (!m.truth.is_null()) {
    const core::JsonDocument truth_doc = core::JsonDocument::from_text(m.truth.dump(), m.file + " (truth)");
    const optics::Pose t = sim::read_pose(truth_doc, "/hmd_from_camera");
    doc["error_vs_truth"] = {{"position_mm", (p.translation() - t.translation()).norm()},
                             {"rotation_deg", angle_between_deg(p.linear(), t.linear())}};
  }
  if (emit_document(doc, f.output, f.json)) return;
  std::printf(
      "camera at %.4f, %.4f, %.4f mm (1σ %.4f, %.4f, %.4f), axis %.5f, %.5f, %.5f; RMS %.4f px over %zu "
      "frames\n",
      p.translation().x(), p.translation().y(), p.translation().z(), pose.position_sd_mm.x(),
      pose.position_sd_mm.y(), pose.position_sd_mm.z(), p.linear()(0, 2), p.linear()(1, 2), p.linear()(2, 2),
      pose.fit.rms_px, det.views.size());
  if (doc.contains("error_vs_truth"))
    std::printf("vs truth: position %.4f mm, rotation %.4f deg\n",
                doc["error_vs_truth"]["position_mm"].get<double>(),
                doc["error_vs_truth"]["rotation_deg"].get<double>());
  if (!f.output.empty()) std::printf("wrote %s\n", f.output.c_str());
}

void run_calibrate_mirror(const PoseFlags& f) {
  calib::Mat9 intrinsics_cov;
  const optics::Camera camera = sim::read_camera_calibration(f.camera, &intrinsics_cov);
  const auto [hmd_from_camera, camera_cov] = sim::read_camera_pose(f.camera_pose);
  const sim::CaptureManifest m = placed_set(f.capture, "mirror");
  const Detections det = detect_in_images(m.images, m.target, cv::Size(camera.width, camera.height));
  if (det.views.empty())
    throw InputError("calibrate mirror: the " + m.target.describe() + " was found in none of the " +
                     std::to_string(m.images.size()) + " frames");
  const calib::MirrorPose mirror = calib::mirror_pose_from_target(
      camera, hmd_from_camera, camera_cov, det.views, m.target, m.target_placement, intrinsics_cov);
  draw_pose_fit(f.overlay, det, camera, mirror.fit, m.target);
  const optics::Vec3 c = mirror.hmd_from_mirror.translation();
  nlohmann::json doc = {{"format", "hmdsim.mirror-pose/1"},
                        {"hmd_from_mirror", sim::pose_json(mirror.hmd_from_mirror)},
                        {"scene_hot_mirror", {{"center_mm", to_json(c)}, {"tilt_deg", mirror.tilt_deg}}},
                        {"roll_deg", mirror.roll_deg},
                        {"center_sd_mm", to_json(mirror.center_sd_mm)},
                        {"tilt_sd_deg", mirror.tilt_sd_deg},
                        {"roll_sd_deg", mirror.roll_sd_deg},
                        {"rms_px", mirror.fit.rms_px},
                        {"frames_used", det.views.size()},
                        {"rejected", det.rejected}};
  if (!m.truth.is_null()) {
    const core::JsonDocument truth_doc = core::JsonDocument::from_text(m.truth.dump(), m.file + " (truth)");
    const optics::Pose t = sim::read_pose(truth_doc, "/hmd_from_mirror");
    const optics::Vec3 n = t.linear().col(2);
    doc["error_vs_truth"] = {
        {"center_mm", (c - t.translation()).norm()},
        {"tilt_deg", mirror.tilt_deg - std::atan2(n.x(), n.z()) * 180.0 / std::numbers::pi},
        {"normal_deg", std::acos(std::clamp(n.dot(mirror.hmd_from_mirror.linear().col(2)), -1.0, 1.0)) *
                           180.0 / std::numbers::pi}};
  }
  if (emit_document(doc, f.output, f.json)) return;
  std::printf(
      "mirror centre %.4f, %.4f, %.4f mm (1σ %.4f, %.4f, %.4f), tilt %.4f° (1σ %.4f), roll %.4f° (1σ %.4f); "
      "RMS %.4f px\n",
      c.x(), c.y(), c.z(), mirror.center_sd_mm.x(), mirror.center_sd_mm.y(), mirror.center_sd_mm.z(),
      mirror.tilt_deg, mirror.tilt_sd_deg, mirror.roll_deg, mirror.roll_sd_deg, mirror.fit.rms_px);
  if (doc.contains("error_vs_truth"))
    std::printf("vs truth: centre %.4f mm, tilt %+.4f deg, normal %.4f deg\n",
                doc["error_vs_truth"]["center_mm"].get<double>(),
                doc["error_vs_truth"]["tilt_deg"].get<double>(),
                doc["error_vs_truth"]["normal_deg"].get<double>());
  if (!f.output.empty()) std::printf("wrote %s\n", f.output.c_str());
}

struct IorCaptureFlags {
  std::string headset, output, distances = "20,35,50";
  std::vector<std::string> overrides;
  double wavelength_nm = 830.0, camera_distance_mm = 60.0;
  std::uint64_t seed = 1;
};

void run_capture_ior(const IorCaptureFlags& f) {
  const sim::Scene scene = sim::load_scene_file(f.headset, f.overrides);
  const sim::CaptureManifest m =
      sim::write_ior_captures(scene, f.wavelength_nm, parse_positive_list(f.distances, "--distances-mm"),
                              f.camera_distance_mm, f.seed, f.output);
  std::printf("wrote %zu views of the 50 mm ring pattern through the lens at %.4g nm and %s\n",
              m.images.size(), f.wavelength_nm, m.file.c_str());
}

struct IorFlags {
  std::string capture, camera, lens, output, overlay;
  calib::IorFitOptions options;
  bool json = false;
};

/// A capture's frame (CV_32FC1 in [0, 1]), refused unless it has `camera`'s size; `camera_is` names
/// that camera in the message ("the headset's camera is").
cv::Mat load_frame_for(const std::string& path, const optics::Camera& camera, const std::string& camera_is) {
  const cv::Mat frame = calib::load_eye_image(path);
  if (frame.cols != camera.width || frame.rows != camera.height)
    throw InputError(path + ": " + std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
                     " px, but " + camera_is + " " + std::to_string(camera.width) + "x" +
                     std::to_string(camera.height));
  return frame;
}

void run_calibrate_ior(const IorFlags& f) {
  if (const std::string why = f.options.validate(); !why.empty()) throw InputError("calibrate ior: " + why);
  const optics::Camera camera = sim::read_camera_calibration(f.camera);
  const optics::System lens = sim::load_system_file(f.lens);
  if (lens.surfaces.size() != 2)
    throw InputError(f.lens + ": the IOR step fits a singlet (two surfaces); this lens has " +
                     std::to_string(lens.surfaces.size()));
  const sim::CaptureManifest m = sim::read_capture_manifest(f.capture);
  if (m.step != "ior") throw InputError(m.file + ": /step: a " + m.step + " set, not an ior set");
  std::vector<calib::IorView> views;
  nlohmann::json per_view = nlohmann::json::array();
  for (size_t k = 0; k < m.images.size(); ++k) {
    const cv::Mat frame = load_frame_for(m.images[k], camera, "the calibrated camera's resolution is");
    cv::Mat grey;
    frame.convertTo(grey, CV_8U, 255.0);
    calib::IorView v;
    v.bench.camera = camera;
    v.bench.camera_distance = m.camera_distance;
    v.bench.ring_radii = m.ring_radii;
    v.bench.pattern_distance = m.pattern_distances[k];
    v.measured_px = calib::measure_ring_radii(grey, camera);
    per_view.push_back({{"image", m.images[k]},
                        {"pattern_distance_mm", m.pattern_distances[k]},
                        {"edges_px", v.measured_px}});
    views.push_back(v);
  }
  const calib::IorFit fit = calib::fit_lens_ior(views, lens, m.wavelength_nm, f.options);
  if (!f.overlay.empty()) {
    // Each view with its measured ring edges (green) and those the fitted IOR synthesises (red, drawn
    // 2 px further out so both show), about the principal point.
    fs::create_directories(f.overlay);
    const optics::Chain chain = sim::bench_lens(lens, m.wavelength_nm, fit.ior);
    for (size_t k = 0; k < views.size(); ++k) {
      cv::Mat grey, rgb;
      calib::load_eye_image(m.images[k]).convertTo(grey, CV_8U, 255.0);
      cv::cvtColor(grey, rgb, cv::COLOR_GRAY2RGB);
      const cv::Point centre(static_cast<int>(std::lround(camera.cx * 16)),
                             static_cast<int>(std::lround(camera.cy * 16)));
      for (size_t e = 0; e < views[k].measured_px.size(); ++e) {
        cv::circle(rgb, centre, static_cast<int>(std::lround(views[k].measured_px[e] * 16)), {0, 255, 0}, 1,
                   cv::LINE_AA, 4);
        if (const std::optional<double> r =
                calib::model_ring_radius(views[k].bench, lens, chain, static_cast<int>(e)))
          cv::circle(rgb, centre, static_cast<int>(std::lround((*r + 2.0) * 16)), {255, 0, 0}, 1, cv::LINE_AA,
                     4);
      }
      const std::string path = (fs::path(f.overlay) / fs::path(m.images[k]).filename()).string();
      sim::write_png_rgb8(path, rgb.cols, rgb.rows, bytes_of(rgb));
    }
  }
  nlohmann::json doc = {{"format", "hmdsim.lens-ior/1"},
                        {"wavelength_nm", m.wavelength_nm},
                        {"ior", fit.ior},
                        {"ior_sd", fit.stddev},
                        {"medium", {{"model", "constant"}, {"n", fit.ior}}},
                        {"rms_px", fit.rms_px},
                        {"edges_matched", fit.edges},
                        {"evaluations", fit.evaluations},
                        {"seconds", fit.seconds},
                        {"views", per_view}};
  if (!m.truth.is_null()) doc["error_vs_truth"] = fit.ior - m.truth.at("lens_ior").get<double>();
  if (emit_document(doc, f.output, f.json)) return;
  std::printf("IOR %.5f ± %.5f at %.4g nm; %d ring edges, RMS %.4f px; %d evaluations, %.2f s\n", fit.ior,
              fit.stddev, m.wavelength_nm, fit.edges, fit.rms_px, fit.evaluations, fit.seconds);
  if (doc.contains("error_vs_truth")) std::printf("vs truth: %+.5f\n", doc["error_vs_truth"].get<double>());
  if (!f.output.empty()) std::printf("wrote %s\n", f.output.c_str());
}

/// A pose at `pointer` of a step's output file, checking its format.
optics::Pose pose_from(const std::string& path, const std::string& format, const std::string& pointer) {
  const core::JsonDocument doc = core::JsonDocument::from_file(path);
  if (!doc.root().is_object() || doc.root().value("format", "") != format)
    doc.fail("/format", "expected \"" + format + "\"");
  if (!doc.root().contains(pointer.substr(1))) doc.fail(pointer, "missing");
  return sim::read_pose(doc, pointer);
}

struct HolderCaptureFlags {
  std::string headset, output;
  std::vector<std::string> overrides;
  int frames = 1, spp = 16;
  std::uint64_t seed = 1;
};

void run_capture_lens_holder(const HolderCaptureFlags& f) {
  const sim::Scene scene = sim::load_scene_file(f.headset, f.overrides);
  const sim::CaptureManifest m = sim::write_lens_holder_captures(scene, f.frames, f.spp, f.seed, f.output);
  std::printf("wrote %zu frames of the lens holder's reflective ring (ring lights only) and %s\n",
              m.images.size(), m.file.c_str());
}

struct HolderFlags {
  std::string capture, nominal, camera, camera_pose, mirror, output, overlay;
  std::vector<std::string> overrides;
  bool json = false;
};

nlohmann::json ellipse_json(const calib::EllipseFit& fit) {
  if (!fit.ellipse) return {{"problem", fit.problem}};
  const calib::Ellipse& e = *fit.ellipse;
  return {{"center_px", {e.center.x(), e.center.y()}},
          {"semi_axes_px", {e.semi_major, e.semi_minor}},
          {"angle_deg", e.angle * 180.0 / std::numbers::pi},
          {"eccentricity", std::sqrt(1.0 - (e.semi_minor * e.semi_minor) / (e.semi_major * e.semi_major))}};
}

void run_calibrate_lens_holder(const HolderFlags& f) {
  calib::HolderView view;
  view.camera = sim::read_camera_calibration(f.camera);
  view.hmd_from_camera = sim::read_camera_pose(f.camera_pose).first;
  view.hmd_from_mirror = pose_from(f.mirror, "hmdsim.mirror-pose/1", "/hmd_from_mirror");
  const sim::Scene nominal = sim::load_scene_file(f.nominal, f.overrides);
  view.face_z = nominal.holder.display_face_z;
  view.inner_radius = nominal.holder.ring_inner_radius;
  view.outer_radius = nominal.holder.ring_outer_radius;
  const sim::CaptureManifest m = sim::read_capture_manifest(f.capture);
  if (m.step != "lens-holder")
    throw InputError(m.file + ": /step: a " + m.step + " set, not a lens-holder set");
  std::vector<calib::EdgePoint> edges;
  cv::Mat first;
  for (const std::string& image : m.images) {
    const cv::Mat frame = load_frame_for(image, view.camera, "the calibrated camera's resolution is");
    cv::Mat grey;
    frame.convertTo(grey, CV_8U, 255.0);
    const std::vector<calib::EdgePoint> found = calib::ring_edge_points(grey);
    if (found.empty())
      throw InputError(image +
                       ": no bright region of 500 px or more: the reflective ring is not in the image");
    edges.insert(edges.end(), found.begin(), found.end());
    if (first.empty()) first = grey;
  }
  const calib::LensHolderFit fit =
      calib::fit_lens_holder(edges, view, calib::LensPlacement::from_pose(nominal.lens.hmd_from_lens));
  if (!f.overlay.empty()) {
    // The first frame with the edge points used (green) and the fitted ring's circles (red).
    fs::create_directories(f.overlay);
    cv::Mat rgb;
    cv::cvtColor(first, rgb, cv::COLOR_GRAY2RGB);
    for (const std::vector<calib::EdgePoint>* points : {&fit.inner, &fit.outer})
      for (const calib::EdgePoint& e : *points)
        cv::circle(rgb,
                   cv::Point(static_cast<int>(std::lround(e.pixel.x() * 16)),
                             static_cast<int>(std::lround(e.pixel.y() * 16))),
                   16, {0, 255, 0}, 1, cv::LINE_AA, 4);
    for (const double radius : {view.inner_radius, view.outer_radius}) {
      std::vector<cv::Point> curve;
      for (const calib::Vec2& p : calib::project_ring(view, fit.lens, radius, 720))
        curve.emplace_back(static_cast<int>(std::lround(p.x() * 16)),
                           static_cast<int>(std::lround(p.y() * 16)));
      cv::polylines(rgb, curve, true, {255, 0, 0}, 1, cv::LINE_AA, 4);
    }
    const std::string path = (fs::path(f.overlay) / fs::path(m.images[0]).filename()).string();
    sim::write_png_rgb8(path, rgb.cols, rgb.rows, bytes_of(rgb));
  }
  constexpr double kDeg = 180.0 / std::numbers::pi;
  const optics::Vec3 centre = fit.lens.ring_center(view.face_z);
  nlohmann::json ellipses;
  for (int c = 0; c < 2; ++c)
    ellipses[c == 0 ? "inner" : "outer"] = {{"measured", ellipse_json(fit.ellipses[c].measured)},
                                            {"synthesised", ellipse_json(fit.ellipses[c].synthesised)}};
  nlohmann::json doc = {
      {"format", "hmdsim.lens-holder/1"},
      {"hmd_from_lens", sim::pose_json(fit.lens.hmd_from_lens())},
      {"scene_lens",
       {{"eye_side_vertex_mm", to_json(fit.lens.vertex)},
        {"yaw_deg", fit.lens.yaw * kDeg},
        {"pitch_deg", fit.lens.pitch * kDeg}}},
      {"ring_center_mm", to_json(centre)},
      {"ring_axis", to_json(fit.lens.axis())},
      {"ring_center_sd_mm", to_json(fit.ring_center_sd_mm)},
      {"vertex_sd_mm", to_json(fit.vertex_sd_mm)},
      {"yaw_sd_deg", fit.yaw_sd_deg},
      {"pitch_sd_deg", fit.pitch_sd_deg},
      {"rms_px", fit.rms_px},
      {"edge_points",
       {{"inner", fit.inner_points}, {"outer", fit.outer_points}, {"rejected", fit.rejected_points}}},
      {"ellipses", ellipses},
      {"syntheses", fit.syntheses},
      {"seconds", fit.seconds},
      {"frames", m.images.size()}};
  if (!m.truth.is_null()) {
    const core::JsonDocument truth_doc = core::JsonDocument::from_text(m.truth.dump(), m.file + " (truth)");
    const calib::LensPlacement t =
        calib::LensPlacement::from_pose(sim::read_pose(truth_doc, "/hmd_from_lens"));
    doc["error_vs_truth"] = {
        {"ring_center_mm", (centre - t.ring_center(view.face_z)).norm()},
        {"vertex_mm", (fit.lens.vertex - t.vertex).norm()},
        {"tilt_deg", std::acos(std::clamp(fit.lens.axis().dot(t.axis()), -1.0, 1.0)) * kDeg},
        {"yaw_deg", (fit.lens.yaw - t.yaw) * kDeg},
        {"pitch_deg", (fit.lens.pitch - t.pitch) * kDeg}};
  }
  if (emit_document(doc, f.output, f.json)) return;
  std::printf(
      "lens holder: ring centre %.4f, %.4f, %.4f mm (1σ %.4f, %.4f, %.4f), yaw %.4f° (1σ %.4f), pitch %.4f° "
      "(1σ %.4f); lens vertex %.4f, %.4f, %.4f mm; RMS %.3f px over %d + %d edge points (%d rejected), %.2f "
      "s\n",
      centre.x(), centre.y(), centre.z(), fit.ring_center_sd_mm.x(), fit.ring_center_sd_mm.y(),
      fit.ring_center_sd_mm.z(), fit.lens.yaw * kDeg, fit.yaw_sd_deg, fit.lens.pitch * kDeg, fit.pitch_sd_deg,
      fit.lens.vertex.x(), fit.lens.vertex.y(), fit.lens.vertex.z(), fit.rms_px, fit.inner_points,
      fit.outer_points, fit.rejected_points, fit.seconds);
  if (doc.contains("error_vs_truth"))
    std::printf("vs truth: ring centre %.4f mm, tilt %.4f deg, lens vertex %.4f mm\n",
                doc["error_vs_truth"]["ring_center_mm"].get<double>(),
                doc["error_vs_truth"]["tilt_deg"].get<double>(),
                doc["error_vs_truth"]["vertex_mm"].get<double>());
  if (!f.output.empty()) std::printf("wrote %s\n", f.output.c_str());
}

struct EyeCaptureFlags {
  std::string headset, output, model;
  std::vector<std::string> overrides;
  calib::RegistrationOptions registration;
  int spp = 4;
  std::uint64_t seed = 1;
  bool quiet = false;
};

nlohmann::json features_json(const calib::GlintFeatures& g) {
  return {{"glint_center_px", {g.glint_center_px.x(), g.glint_center_px.y()}},
          {"glint_diameter_px", g.glint_diameter_px},
          {"pupil_center_px", {g.pupil_center_px.x(), g.pupil_center_px.y()}},
          {"glints", g.glints},
          {"ring_rms_px", g.ring_rms_px},
          {"ring_glints", g.ring_glints}};
}

void run_capture_eye(const EyeCaptureFlags& f) {
  // The simulated user is the headset with the overrides (the truth); the loop's controller knows
  // only the model: --model, or the headset file as it is. The tracker's lens mask comes from the
  // first frame (as `hmdsim track` takes it).
  const sim::Scene scene = sim::load_scene_file(f.headset, f.overrides);
  const sim::Scene model = sim::load_scene_file(f.model.empty() ? f.headset : f.model);
  if (const std::string why = f.registration.validate(); !why.empty())
    throw InputError("capture eye: " + why);
  const Eigen::Matrix2d step = calib::display_from_image_step(model);
  cv::Mat mask;
  const calib::TrackerOptions tracker = calib::gaze_chain_tracker();
  std::vector<sim::SensorImage> frames;
  nlohmann::json rotations = nlohmann::json::array();
  core::Progress progress("capture eye", "steps", f.quiet);
  const auto look = [&](const calib::Vec2& marker, int k) -> std::optional<calib::GlintFeatures> {
    const std::optional<calib::LookingAt> seen =
        calib::render_looking_at(scene, marker, {}, f.spp, f.seed * 7919u + static_cast<std::uint64_t>(k));
    if (!seen) return std::nullopt;
    frames.push_back(seen->image);
    rotations.push_back({seen->rotation.yaw_deg, seen->rotation.pitch_deg});
    const cv::Mat frame = calib::frame_from_sensor(seen->image);
    if (mask.empty()) mask = calib::lens_mask_from_image(frame);
    const calib::PupilResult tracked = calib::track_pupil(frame, mask, tracker);
    const std::optional<calib::GlintFeatures> g =
        tracked.ellipse ? calib::frame_glint_features(frame, *tracked.ellipse) : std::nullopt;
    char status[96];
    std::snprintf(status, sizeof status, "step %d, |c_g - c_p| = %.3f px", k + 1,
                  g ? (g->glint_center_px - g->pupil_center_px).norm() : -1.0);
    progress.status(status);
    return g;
  };
  const calib::Vec2 centre(0.5 * model.display.width_px - 0.5, 0.5 * model.display.height_px - 0.5);
  const calib::Registration reg = calib::register_eye(look, step, centre, f.registration);
  progress.finish();
  if (frames.empty())
    throw InputError("capture eye: the eye cannot look at the display's centre through the lens");
  nlohmann::json steps = nlohmann::json::array();
  for (const calib::RegistrationStep& st : reg.steps) {
    nlohmann::json j = {{"marker_px", {st.marker_px.x(), st.marker_px.y()}}};
    if (st.features) j.update(features_json(*st.features));
    steps.push_back(j);
  }
  const nlohmann::json truth = {
      {"eye_center_mm", to_json(scene.eye.center_in_hmd)},
      {"eye_to_lens_mm", calib::eye_to_lens_distance(scene, scene.eye.center_in_hmd)},
      {"rotations_deg", rotations}};
  const sim::CaptureManifest m =
      sim::write_eye_captures(scene, frames, steps, reg.converged, truth, f.seed, f.output);
  std::printf("wrote %zu registration frames (%s) and %s\n", m.images.size(),
              reg.converged ? "converged" : "did not converge", m.file.c_str());
  if (!reg.converged)
    throw InputError("capture eye: the registration did not converge in " + std::to_string(reg.steps.size()) +
                     " steps (the set is written for inspection)");
}

struct EyeFlags {
  std::string capture, headset, glint_lut, output, overlay;
  double max_miss_px = 1.0;
  bool json = false;
};

void run_calibrate_eye(const EyeFlags& f) {
  const sim::Scene headset = sim::load_scene_file(f.headset);
  const calib::GlintLut lut = calib::read_glint_lut(f.glint_lut, gaze_lut::headset_file_hash(f.headset));
  const sim::CaptureManifest m = sim::read_capture_manifest(f.capture);
  if (m.step != "eye") throw InputError(m.file + ": /step: a " + m.step + " set, not an eye set");
  const std::string& image = m.images.back();
  const cv::Mat frame = load_frame_for(image, headset.camera.intrinsics, "the headset's camera is");
  const cv::Mat mask = calib::lens_mask_from_image(calib::load_eye_image(m.images.front()));
  if (cv::countNonZero(mask) == 0)
    throw InputError(m.images.front() + ": no lit lens region to take the lens mask from");
  const calib::TrackerOptions tracker = calib::gaze_chain_tracker();
  const calib::PupilResult tracked = calib::track_pupil(frame, mask, tracker);
  const std::optional<calib::GlintFeatures> g =
      tracked.ellipse ? calib::frame_glint_features(frame, *tracked.ellipse) : std::nullopt;
  if (!g)
    throw InputError(image + ": no " +
                     std::string(tracked.ellipse ? "glint ring (five or more glints)" : "pupil") +
                     " in the registered frame");
  const double miss = (g->glint_center_px - g->pupil_center_px).norm();
  if (miss > f.max_miss_px)
    throw InputError(image + ": not registered: the glint ring's centre is " + core::format_number(miss) +
                     " px from the pupil centre (at most " + core::format_number(f.max_miss_px) +
                     "; run the registration until it converges)");
  const calib::EyeLocation loc = calib::locate_eye(lut, *g, headset);
  if (!f.overlay.empty()) {
    fs::create_directories(f.overlay);
    // The tracker's drawing, and the glint ring step 6 measured (its mean circle and centre, magenta).
    const cv::Mat rgb = calib::draw_overlay(frame, tracked);
    const cv::Point centre(static_cast<int>(std::lround(g->glint_center_px.x() * 16)),
                           static_cast<int>(std::lround(g->glint_center_px.y() * 16)));
    cv::circle(rgb, centre, static_cast<int>(std::lround(g->glint_diameter_px * 8)), {255, 0, 255}, 1,
               cv::LINE_AA, 4);
    cv::drawMarker(rgb, cv::Point(centre.x / 16, centre.y / 16), {255, 0, 255}, cv::MARKER_TILTED_CROSS, 7);
    sim::write_png_rgb8((fs::path(f.overlay) / fs::path(image).filename()).string(), rgb.cols, rgb.rows,
                        bytes_of(rgb));
  }
  nlohmann::json doc = {{"format", "hmdsim.eye-position/1"},
                        {"eye_center_mm", to_json(loc.eye_center_mm)},
                        {"eye_to_lens_mm", loc.eye_to_lens_mm},
                        {"eye_center_sd_mm", to_json(loc.eye_center_sd_mm)},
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
    doc["error_vs_truth"] = {
        {"eye_center_mm", (loc.eye_center_mm - truth).norm()},
        {"eye_center_xyz_mm", to_json(loc.eye_center_mm - truth)},
        {"eye_to_lens_mm", loc.eye_to_lens_mm - m.truth.at("eye_to_lens_mm").get<double>()}};
  }
  if (emit_document(doc, f.output, f.json)) return;
  std::printf(
      "eye centre %.4f, %.4f, %.4f mm (1σ %.4f, %.4f, %.4f), %.4f mm from the lens (1σ %.4f); glint ring "
      "%.3f "
      "px across, %.3f px from the pupil centre; LUT residual %.4f px%s\n",
      loc.eye_center_mm.x(), loc.eye_center_mm.y(), loc.eye_center_mm.z(), loc.eye_center_sd_mm.x(),
      loc.eye_center_sd_mm.y(), loc.eye_center_sd_mm.z(), loc.eye_to_lens_mm, loc.eye_to_lens_sd_mm,
      g->glint_diameter_px, miss, loc.feature_residual_px, loc.inside ? "" : " (outside the LUT's grid)");
  if (doc.contains("error_vs_truth"))
    std::printf("vs truth: eye centre %.4f mm, eye-to-lens %+.4f mm\n",
                doc["error_vs_truth"]["eye_center_mm"].get<double>(),
                doc["error_vs_truth"]["eye_to_lens_mm"].get<double>());
  if (!f.output.empty()) std::printf("wrote %s\n", f.output.c_str());
}

struct HeadsetFlags {
  std::string nominal, output, camera, camera_pose, mirror, lens_profile, lens_holder, eye;
  std::vector<std::string> ior;
};

void run_calibrate_headset(const HeadsetFlags& f) {
  sim::HeadsetCalibration c;
  if (!f.camera.empty()) c.camera = sim::read_camera_calibration(f.camera);
  if (!f.camera_pose.empty()) c.hmd_from_camera = sim::read_camera_pose(f.camera_pose).first;
  if (!f.mirror.empty()) c.hmd_from_mirror = pose_from(f.mirror, "hmdsim.mirror-pose/1", "/hmd_from_mirror");
  if (!f.lens_profile.empty()) {
    c.hmd_from_lens = pose_from(f.lens_profile, "hmdsim.lens-profile/1", "/hmd_from_lens");
    const core::JsonDocument doc = core::JsonDocument::from_file(f.lens_profile);
    if (!doc.root().contains("system_file") || !doc.root()["system_file"].is_string())
      doc.fail("/system_file", "the report names no lens system file (run calibrate lens-profile with -o)");
    c.lens_system_file =
        (fs::path(f.lens_profile).parent_path() / doc.root()["system_file"].get<std::string>()).string();
  }
  // The holder's pose is the lens's as the user set it: it replaces the scan's (step 3).
  if (!f.lens_holder.empty())
    c.hmd_from_lens = pose_from(f.lens_holder, "hmdsim.lens-holder/1", "/hmd_from_lens");
  if (!f.eye.empty()) {
    const core::JsonDocument doc = core::JsonDocument::from_file(f.eye);
    core::ObjectReader r(doc, "");
    if (r.string("format") != "hmdsim.eye-position/1") r.fail("format", "expected \"hmdsim.eye-position/1\"");
    const std::vector<double> v = r.numbers("eye_center_mm");
    if (v.size() != 3) r.fail("eye_center_mm", "expected 3 numbers");
    c.eye_center = optics::Vec3(v[0], v[1], v[2]);
  }
  if (f.ior.size() > 2) throw InputError("--ior: give one or two IOR files (two wavelengths)");
  for (const std::string& path : f.ior) {
    const core::JsonDocument doc = core::JsonDocument::from_file(path);
    core::ObjectReader r(doc, "");
    if (r.string("format") != "hmdsim.lens-ior/1") r.fail("format", "expected \"hmdsim.lens-ior/1\"");
    c.lens_ior.emplace_back(r.number("wavelength_nm"), r.number("ior"));
  }
  sim::write_calibrated_scene(f.nominal, c, f.output);
  std::printf("wrote %s\n", f.output.c_str());
}

// `capture all` and `calibrate all`: the steps in order over one directory (docs/calibration.md,
// "All steps"). Orchestration only: each stage is the single-step command's own code.
void stage(const std::string& name) {
  std::printf("== %s\n", name.c_str());
}

}  // namespace

void run_capture_all(const AllCaptureFlags& f) {
  const fs::path dir = f.output;
  const sim::Scene scene = sim::load_scene_file(f.headset, f.overrides);  // checks the scene once, first
  CaptureFlags camera{f.headset, (dir / "camera").string(), f.overrides, {}, 30, f.seed, true};
  stage("camera intrinsics");
  run_capture_camera(camera);
  for (const std::string step : {"camera-pose", "mirror"}) {
    stage(step);
    run_capture_placed({f.headset, (dir / step).string(), f.overrides, {}, 3, f.seed}, step);
  }
  stage("lens scan");
  ScanFlags scan{f.headset, (dir / "lens-scan.ply").string(), f.overrides, {}};
  scan.options.seed = f.seed;
  run_capture_lens_scan(scan);
  for (const double wl : {scene.wavelength_nm, f.visible_nm}) {
    stage("lens IOR at " + core::format_number(wl) + " nm");
    IorCaptureFlags ior{
        f.headset, (dir / ("ior-" + core::format_number(wl))).string(), "20,35,50", f.overrides, wl, 60.0,
        f.seed};
    run_capture_ior(ior);
  }
  stage("lens holder");
  run_capture_lens_holder({f.headset, (dir / "lens-holder").string(), f.overrides, 1, 16, f.seed});
  stage("eye registration");
  EyeCaptureFlags eye;
  eye.headset = f.headset;
  eye.output = (dir / "eye").string();
  eye.overrides = f.overrides;
  eye.seed = f.seed;
  run_capture_eye(eye);
}

void run_calibrate_all(const AllFlags& f) {
  const fs::path in = f.captures, out = fs::path(f.output).parent_path();
  if (!fs::is_directory(in)) throw InputError(f.captures + ": not a directory of capture sets");
  if (!fs::exists(in / "camera" / "capture.json"))
    throw InputError(f.captures + ": no camera/capture.json (the camera intrinsics set comes first)");
  if (!out.empty()) fs::create_directories(out);
  const auto at = [&](const std::string& name) { return (out / name).string(); };
  HeadsetFlags headset;
  headset.nominal = f.nominal;
  headset.output = f.output;

  stage("1 camera intrinsics");
  CameraFlags camera;
  camera.inputs = {(in / "camera").string()};
  camera.output = headset.camera = at("camera.json");
  camera.overlay = at("camera_overlay");
  run_calibrate_camera(camera);
  if (fs::exists(in / "camera-pose" / "capture.json")) {
    stage("2 camera pose");
    run_calibrate_camera_pose({(in / "camera-pose").string(), camera.output, "",
                               headset.camera_pose = at("pose.json"), at("pose_overlay")});
    if (fs::exists(in / "mirror" / "capture.json")) {
      stage("2 mirror");
      run_calibrate_mirror({(in / "mirror").string(), camera.output, headset.camera_pose,
                            headset.mirror = at("mirror.json"), at("mirror_overlay")});
    }
  }
  std::string lens;
  for (const char* cloud : {"lens-scan.ply", "lens-scan.xyz"}) {
    if (!fs::exists(in / cloud)) continue;
    stage("3 lens profile");
    ProfileFlags profile;
    profile.cloud = (in / cloud).string();
    profile.output = lens = at("lens.json");
    profile.report = headset.lens_profile = at("lens_report.json");
    run_calibrate_lens_profile(profile);
    break;
  }
  std::vector<fs::path> ior_sets;
  for (const fs::directory_entry& e : fs::directory_iterator(in))
    if (e.is_directory() && e.path().filename().string().rfind("ior-", 0) == 0 &&
        fs::exists(e.path() / "capture.json"))
      ior_sets.push_back(e.path());
  std::sort(ior_sets.begin(), ior_sets.end());
  if (!ior_sets.empty() && lens.empty())
    throw InputError(f.captures + ": the IOR sets need the lens scan (lens-scan.ply) for the lens geometry");
  for (const fs::path& set : ior_sets) {
    stage("4 lens IOR (" + set.filename().string() + ")");
    IorFlags ior;
    ior.capture = set.string();
    ior.camera = camera.output;
    ior.lens = lens;
    ior.output = at(set.filename().string() + ".json");
    ior.overlay = at(set.filename().string() + "_overlay");
    run_calibrate_ior(ior);
    headset.ior.push_back(ior.output);
  }
  if (fs::exists(in / "lens-holder" / "capture.json")) {
    if (headset.mirror.empty())
      throw InputError(f.captures +
                       ": the lens-holder set needs the camera-pose and mirror sets (camera-pose/, mirror/)");
    stage("5 lens holder");
    HolderFlags holder;
    holder.capture = (in / "lens-holder").string();
    holder.nominal = f.nominal;
    holder.camera = camera.output;
    holder.camera_pose = headset.camera_pose;
    holder.mirror = headset.mirror;
    holder.output = headset.lens_holder = at("lens_holder.json");
    holder.overlay = at("lens_holder_overlay");
    run_calibrate_lens_holder(holder);
  }
  if (fs::exists(in / "eye" / "capture.json")) {
    // Step 6 needs the calibrated optics: the headset of steps 1–5 first (optics.json), its glint
    // LUT, then the eye; the calibrated headset then has all six.
    stage("calibrated optics (steps 1-5)");
    HeadsetFlags optics = headset;
    optics.output = at("optics.json");
    run_calibrate_headset(optics);
    stage("6 glint LUT");
    const sim::Scene calibrated = sim::load_scene_file(optics.output);
    calib::GlintLutOptions grid;
    grid.render_spp = f.glint_render_spp;
    const calib::GlintLut lut =
        calib::build_glint_lut(calibrated, gaze_lut::headset_file_hash(optics.output), grid);
    core::write_file_atomically(at("glint_lut.json"), calib::encode_glint_lut(lut));
    std::printf("wrote %s: %zu eye positions\n", at("glint_lut.json").c_str(), lut.nodes.size());
    stage("6 eye");
    EyeFlags eye;
    eye.capture = (in / "eye").string();
    eye.headset = optics.output;
    eye.glint_lut = at("glint_lut.json");
    eye.output = headset.eye = at("eye.json");
    eye.overlay = at("eye_overlay");
    run_calibrate_eye(eye);
  }
  stage("calibrated headset");
  run_calibrate_headset(headset);
  // The report: every step's document (values, residuals, 1σ, errors against a simulated truth).
  nlohmann::json report = {
      {"format", "hmdsim.calibration-report/1"}, {"captures", f.captures}, {"calibrated_headset", f.output}};
  const std::vector<std::pair<std::string, std::string>> steps = {
      {"camera", headset.camera},           {"camera_pose", headset.camera_pose},
      {"mirror", headset.mirror},           {"lens_profile", headset.lens_profile},
      {"lens_holder", headset.lens_holder}, {"eye", headset.eye}};
  for (const auto& [key, file] : steps)
    if (!file.empty()) report[key] = core::JsonDocument::from_file(file).root();
  for (const std::string& file : headset.ior)
    report["ior"].push_back(core::JsonDocument::from_file(file).root());
  core::write_file_atomically(at("report.json"), report.dump(2) + "\n");
  std::printf("wrote %s\n", at("report.json").c_str());
}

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

  for (const std::string step : {"camera-pose", "mirror"}) {
    auto placed = std::make_shared<PlacedCaptureFlags>();
    CLI::App* pc = capture->add_subcommand(
        step, step == "mirror"
                  ? "The calibrated camera's view of a pattern fixed on the hot mirror's coated face"
                  : "The camera's view of a pattern fixed on the display, the hot mirror taken out");
    pc->add_option("HEADSET", placed->headset, "Headset scene (its true camera and mirror poses)")
        ->required();
    pc->add_option("-o,--output", placed->output, "Directory for frame_NN.png and capture.json (created)")
        ->required();
    pc->add_option("--set", placed->overrides, "Override a scene field: key.path=value (repeatable)");
    pc->add_option("--frames", placed->frames, "Frames of the static view (each with its own noise)")
        ->capture_default_str();
    pc->add_option("--seed", placed->seed, "Seed of the sensor noise")->capture_default_str();
    placed->target.add(pc);
    pc->callback([placed, step] { run_capture_placed(*placed, step); });
  }

  auto all_cap = std::make_shared<AllCaptureFlags>();
  CLI::App* ac =
      capture->add_subcommand("all", "Every calibration capture set of a headset, in calibrate all's layout");
  ac->add_option("HEADSET", all_cap->headset, "Headset scene (the truth)")->required();
  ac->add_option("-o,--output", all_cap->output, "Directory to fill")->required();
  ac->add_option("--set", all_cap->overrides, "Override a scene field: key.path=value (repeatable)");
  ac->add_option("--seed", all_cap->seed, "Seed of every capture")->capture_default_str();
  ac->add_option("--visible-nm", all_cap->visible_nm, "The second IOR wavelength (the first is the scene's)")
      ->capture_default_str();
  ac->callback([all_cap] { run_capture_all(*all_cap); });

  auto ior_cap = std::make_shared<IorCaptureFlags>();
  CLI::App* ic = capture->add_subcommand(
      "ior", "Views of a 50 mm ring pattern through the headset's lens at known distances (IOR step)");
  ic->add_option("HEADSET", ior_cap->headset, "Headset scene: its lens (with its true medium) and eye camera")
      ->required();
  ic->add_option("-o,--output", ior_cap->output, "Directory for distance_NN.png and capture.json (created)")
      ->required();
  ic->add_option("--set", ior_cap->overrides, "Override a scene field: key.path=value (repeatable)");
  ic->add_option("--wavelength-nm", ior_cap->wavelength_nm, "Wavelength of the light and camera")
      ->capture_default_str();
  ic->add_option("--distances-mm", ior_cap->distances, "Pattern distances behind the lens, comma-separated")
      ->capture_default_str();
  ic->add_option("--camera-distance-mm", ior_cap->camera_distance_mm,
                 "Camera centre to the lens's first vertex")
      ->capture_default_str();
  ic->add_option("--seed", ior_cap->seed, "Seed of the sensor noise")->capture_default_str();
  ic->callback([ior_cap] { run_capture_ior(*ior_cap); });

  auto holder_cap = std::make_shared<HolderCaptureFlags>();
  CLI::App* hc = capture->add_subcommand(
      "lens-holder", "The eye camera's view of the lens holder's reflective ring, only the ring lights on");
  hc->add_option("HEADSET", holder_cap->headset, "Headset scene (its true lens pose)")->required();
  hc->add_option("-o,--output", holder_cap->output, "Directory for frame_NN.png and capture.json (created)")
      ->required();
  hc->add_option("--set", holder_cap->overrides, "Override a scene field: key.path=value (repeatable)");
  hc->add_option("--frames", holder_cap->frames, "Frames (each with its own noise)")->capture_default_str();
  hc->add_option("--spp", holder_cap->spp, "Samples per pixel of the render")->capture_default_str();
  hc->add_option("--seed", holder_cap->seed, "Seed of the sampling and the sensor noise")
      ->capture_default_str();
  hc->callback([holder_cap] { run_capture_lens_holder(*holder_cap); });

  auto eye_cap = std::make_shared<EyeCaptureFlags>();
  CLI::App* ec = capture->add_subcommand(
      "eye",
      "The glint-guided registration loop of step 6, simulated: rendered frames of the eye following "
      "the marker");
  ec->add_option("HEADSET", eye_cap->headset, "Headset scene (the truth: its eye position)")->required();
  ec->add_option("-o,--output", eye_cap->output, "Directory for step_NN.png and capture.json (created)")
      ->required();
  ec->add_option("--set", eye_cap->overrides,
                 "Override a scene field of the truth: key.path=value (repeatable)");
  ec->add_option("--model", eye_cap->model,
                 "The headset model the loop's controller uses (marker step, lens mask); default: HEADSET "
                 "without the --set overrides");
  ec->add_option("--alpha", eye_cap->registration.alpha, "α of the marker step")->capture_default_str();
  ec->add_option("--tolerance-px", eye_cap->registration.tolerance_px,
                 "Converged when |c_g − c_p| is below this")
      ->capture_default_str();
  ec->add_option("--max-iterations", eye_cap->registration.max_iterations, "Frames at most")
      ->capture_default_str();
  ec->add_option("--spp", eye_cap->spp, "Samples per pixel of each render")->capture_default_str();
  ec->add_option("--seed", eye_cap->seed, "Seed of the sampling and the sensor noise")->capture_default_str();
  ec->add_flag("-q,--quiet", eye_cap->quiet, "No progress on the terminal");
  ec->callback([eye_cap] { run_capture_eye(*eye_cap); });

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
  auto cpose = std::make_shared<PoseFlags>();
  CLI::App* cp = calibrate->add_subcommand("camera-pose",
                                           "The eye camera's pose in the HMD frame from the display pattern");
  cp->add_option("CAPTURES", cpose->capture, "A camera-pose capture set (directory with capture.json)")
      ->required();
  cp->add_option("--camera", cpose->camera, "The camera's intrinsics (hmdsim calibrate camera -o)")
      ->required();
  cp->add_option("-o,--output", cpose->output, "Camera-pose JSON to write");
  cp->add_option("--overlay", cpose->overlay,
                 "Directory for the frame with found (green) and fitted (red) features");
  cp->add_flag("--json", cpose->json, "Print the result as JSON");
  cp->callback([cpose] { run_calibrate_camera_pose(*cpose); });

  auto mpose = std::make_shared<PoseFlags>();
  CLI::App* mp =
      calibrate->add_subcommand("mirror", "The hot mirror's pose from the pattern on its coated face");
  mp->add_option("CAPTURES", mpose->capture, "A mirror capture set (directory with capture.json)")
      ->required();
  mp->add_option("--camera", mpose->camera, "The camera's intrinsics (hmdsim calibrate camera -o)")
      ->required();
  mp->add_option("--camera-pose", mpose->camera_pose, "The camera's pose (hmdsim calibrate camera-pose -o)")
      ->required();
  mp->add_option("-o,--output", mpose->output, "Mirror-pose JSON to write");
  mp->add_option("--overlay", mpose->overlay,
                 "Directory for the frame with found (green) and fitted (red) features");
  mp->add_flag("--json", mpose->json, "Print the result as JSON");
  mp->callback([mpose] { run_calibrate_mirror(*mpose); });

  auto ior = std::make_shared<IorFlags>();
  CLI::App* io =
      calibrate->add_subcommand("ior", "The lens's IOR at the captures' wavelength (analysis-by-synthesis)");
  io->add_option("CAPTURES", ior->capture, "An ior capture set (directory with capture.json)")->required();
  io->add_option("--camera", ior->camera, "The bench camera's intrinsics (hmdsim calibrate camera -o)")
      ->required();
  io->add_option("--lens", ior->lens,
                 "The lens's geometry (hmdsim calibrate lens-profile -o, or a system file)")
      ->required();
  io->add_option("--min-ior", ior->options.min_ior, "Lower bound")->capture_default_str();
  io->add_option("--max-ior", ior->options.max_ior, "Upper bound")->capture_default_str();
  io->add_option("-o,--output", ior->output,
                 "IOR JSON to write (its medium fits a scene's headset.lens.medium)");
  io->add_option(
      "--overlay", ior->overlay,
      "Directory for each view with its measured (green) and synthesised (red, drawn 2 px out) ring edges");
  io->add_flag("--json", ior->json, "Print the result as JSON");
  io->callback([ior] { run_calibrate_ior(*ior); });

  auto holder = std::make_shared<HolderFlags>();
  CLI::App* lh = calibrate->add_subcommand(
      "lens-holder", "The lens holder's (and lens's) pose from its reflective ring (analysis-by-synthesis)");
  lh->add_option("CAPTURES", holder->capture, "A lens-holder capture set (directory with capture.json)")
      ->required();
  lh->add_option(
        "--nominal", holder->nominal,
        "The headset's nominal scene: the ring's CAD geometry and the lens's nominal pose (the start)")
      ->required();
  lh->add_option("--set", holder->overrides, "Overrides of the --nominal scene");
  lh->add_option("--camera", holder->camera, "The camera's intrinsics (hmdsim calibrate camera -o)")
      ->required();
  lh->add_option("--camera-pose", holder->camera_pose, "The camera's pose (hmdsim calibrate camera-pose -o)")
      ->required();
  lh->add_option("--mirror", holder->mirror, "The mirror's pose (hmdsim calibrate mirror -o)")->required();
  lh->add_option("-o,--output", holder->output,
                 "Lens-holder JSON to write (calibrate headset --lens-holder)");
  lh->add_option("--overlay", holder->overlay,
                 "Directory for the first frame with the edge points used (green) and the fitted ring (red)");
  lh->add_flag("--json", holder->json, "Print the result as JSON");
  lh->callback([holder] { run_calibrate_lens_holder(*holder); });

  auto eye = std::make_shared<EyeFlags>();
  CLI::App* ey = calibrate->add_subcommand(
      "eye",
      "The eye's position and its distance to the lens from the registered frame's glints (glint LUT)");
  ey->add_option("CAPTURES", eye->capture, "An eye capture set (hmdsim capture eye)")->required();
  ey->add_option("--headset", eye->headset, "The calibrated headset the glint LUT was built from")
      ->required();
  ey->add_option("--glint-lut", eye->glint_lut, "Glint LUT (hmdsim lut glint)")->required();
  ey->add_option("--max-miss-px", eye->max_miss_px,
                 "Refuse a frame whose glint-ring centre is farther than this from the pupil centre")
      ->capture_default_str();
  ey->add_option("-o,--output", eye->output, "Eye-position JSON to write (calibrate headset --eye)");
  ey->add_option("--overlay", eye->overlay, "Directory for the registered frame with pupil and glints drawn");
  ey->add_flag("--json", eye->json, "Print the result as JSON");
  ey->callback([eye] { run_calibrate_eye(*eye); });

  auto all = std::make_shared<AllFlags>();
  CLI::App* al = calibrate->add_subcommand("all",
                                           "Run every step on a directory of capture sets (as capture all "
                                           "writes it) and write the calibrated headset");
  al->add_option(
        "CAPTURES", all->captures,
        "camera/, camera-pose/, mirror/, lens-scan.ply, ior-*/, lens-holder/, eye/ (docs/calibration.md)")
      ->required();
  al->add_option("--nominal", all->nominal, "The headset's nominal (CAD) scene, which the results update")
      ->required();
  al->add_option("-o,--output", all->output, "Calibrated headset to write; the steps' files go beside it")
      ->required();
  al->add_option("--glint-render-spp", all->glint_render_spp,
                 "The glint LUT's renders (samples per pixel; 0: exact labels, faster, biased by the glint "
                 "centroids)")
      ->capture_default_str();
  al->callback([all] { run_calibrate_all(*all); });

  auto headset = std::make_shared<HeadsetFlags>();
  CLI::App* hs = calibrate->add_subcommand(
      "headset", "Write the calibrated headset file: the nominal scene with the steps' results put in");
  hs->add_option("NOMINAL", headset->nominal, "The headset's nominal (CAD) scene")->required();
  hs->add_option("-o,--output", headset->output, "Calibrated headset scene to write")->required();
  hs->add_option("--camera", headset->camera, "Step 1: calibrate camera -o");
  hs->add_option("--camera-pose", headset->camera_pose, "Step 2: calibrate camera-pose -o");
  hs->add_option("--mirror", headset->mirror, "Step 2: calibrate mirror -o");
  hs->add_option("--lens-profile", headset->lens_profile, "Step 3: calibrate lens-profile --report");
  hs->add_option("--ior", headset->ior, "Step 4: calibrate ior -o, at one or two wavelengths (repeat)");
  hs->add_option("--eye", headset->eye, "Step 6: calibrate eye -o (the eye's centre)");
  hs->add_option("--lens-holder", headset->lens_holder,
                 "Step 5: calibrate lens-holder -o (its lens pose replaces the lens profile's)");
  hs->callback([headset] { run_calibrate_headset(*headset); });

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
  lp->add_option("--report", profile->report,
                 "Report JSON to write (with hmd_from_lens and the system file: calibrate headset reads it)");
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
