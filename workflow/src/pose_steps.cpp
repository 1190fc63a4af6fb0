#include "hmd/workflow/pose_steps.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

#include "frames.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/sim/capture_set.hpp"
#include "hmd/workflow/camera_step.hpp"

namespace hmd::workflow {
namespace {

namespace fs = std::filesystem;
using sim::vec3_json;

/// The first used frame with its found (green) and fitted (red) features, in `dir`.
void draw_pose_fit(const std::string& dir, const detail::Detections& det, const optics::Camera& camera,
                   const calib::TargetPose& fit, const sim::PlanarTarget& target) {
  if (dir.empty()) return;
  fs::create_directories(dir);
  detail::draw_view(det.used[0], det.views[0], calib::reproject(camera, fit.camera_from_target, target),
                    detail::overlay_path(dir, det.used[0]));
}

/// Rotation angle (deg) between two rotations.
double angle_between_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180.0 / std::numbers::pi;
}

/// The set's frames with the target found, at the calibrated camera's size; InputError for none.
detail::Detections found_in(const sim::CaptureManifest& m, const optics::Camera& camera, const std::string& step) {
  detail::Detections det = detail::detect_in_images(m.images, m.target, cv::Size(camera.width, camera.height));
  if (det.views.empty())
    throw InputError("calibrate " + step + ": the " + m.target.describe() + " was found in none of the " +
                     std::to_string(m.images.size()) + " frames");
  return det;
}

/// The set's true pose at `pointer` of its truth.
optics::Pose true_pose(const sim::CaptureManifest& m, const std::string& pointer) {
  const core::JsonDocument truth_doc = core::JsonDocument::from_text(m.truth.dump(), m.file + " (truth)");
  return sim::read_pose(truth_doc, pointer);
}

}  // namespace

CameraPoseReport calibrate_camera_pose_step(const PoseStepOptions& o) {
  calib::Mat9 intrinsics_cov;
  const optics::Camera camera = read_camera_calibration(o.camera, &intrinsics_cov);
  const sim::CaptureManifest m = detail::read_set(o.capture, "camera-pose");
  const detail::Detections det = found_in(m, camera, "camera-pose");
  CameraPoseReport r;
  r.pose = calib::camera_pose_from_display(camera, det.views, m.target, m.target_placement, intrinsics_cov);
  const calib::CameraPose& pose = r.pose;
  draw_pose_fit(o.overlay, det, camera, pose.fit, m.target);
  const optics::Pose& p = pose.hmd_from_camera;
  std::vector<double> cov(pose.covariance.data(), pose.covariance.data() + 36);  // symmetric: either order
  // The scene's camera keys: look 40 mm along the axis; up is the image's −y.
  r.document = {{"format", "hmdsim.camera-pose/1"},
                {"hmd_from_camera", sim::pose_json(p)},
                {"covariance", cov},
                {"position_sd_mm", vec3_json(pose.position_sd_mm)},
                {"rotation_sd_deg", vec3_json(pose.rotation_sd_deg)},
                {"scene_camera",
                 {{"position_mm", vec3_json(p.translation())},
                  {"look_at_mm", vec3_json(p.translation() + 40.0 * p.linear().col(2))},
                  {"up", vec3_json(-p.linear().col(1))}}},
                {"rms_px", pose.fit.rms_px},
                {"frames_used", det.views.size()},
                {"rejected", det.rejected}};
  if (!m.truth.is_null()) {
    const optics::Pose t = true_pose(m, "/hmd_from_camera");
    r.document["error_vs_truth"] = {{"position_mm", (p.translation() - t.translation()).norm()},
                                    {"rotation_deg", angle_between_deg(p.linear(), t.linear())}};
  }
  r.add("camera at %.4f, %.4f, %.4f mm (1σ %.4f, %.4f, %.4f), axis %.5f, %.5f, %.5f; RMS %.4f px over %zu frames",
        p.translation().x(), p.translation().y(), p.translation().z(), pose.position_sd_mm.x(),
        pose.position_sd_mm.y(), pose.position_sd_mm.z(), p.linear()(0, 2), p.linear()(1, 2), p.linear()(2, 2),
        pose.fit.rms_px, det.views.size());
  if (r.document.contains("error_vs_truth"))
    r.add("vs truth: position %.4f mm, rotation %.4f deg", r.document["error_vs_truth"]["position_mm"].get<double>(),
          r.document["error_vs_truth"]["rotation_deg"].get<double>());
  r.write(o.output);
  return r;
}

MirrorPoseReport calibrate_mirror_step(const PoseStepOptions& o) {
  calib::Mat9 intrinsics_cov;
  const optics::Camera camera = read_camera_calibration(o.camera, &intrinsics_cov);
  const auto [hmd_from_camera, camera_cov] = read_camera_pose(o.camera_pose);
  const sim::CaptureManifest m = detail::read_set(o.capture, "mirror");
  const detail::Detections det = found_in(m, camera, "mirror");
  MirrorPoseReport r;
  r.mirror = calib::mirror_pose_from_target(camera, hmd_from_camera, camera_cov, det.views, m.target,
                                            m.target_placement, intrinsics_cov);
  const calib::MirrorPose& mirror = r.mirror;
  draw_pose_fit(o.overlay, det, camera, mirror.fit, m.target);
  const optics::Vec3 c = mirror.hmd_from_mirror.translation();
  r.document = {{"format", "hmdsim.mirror-pose/1"},
                {"hmd_from_mirror", sim::pose_json(mirror.hmd_from_mirror)},
                {"scene_hot_mirror", {{"center_mm", vec3_json(c)}, {"tilt_deg", mirror.tilt_deg}}},
                {"roll_deg", mirror.roll_deg},
                {"center_sd_mm", vec3_json(mirror.center_sd_mm)},
                {"tilt_sd_deg", mirror.tilt_sd_deg},
                {"roll_sd_deg", mirror.roll_sd_deg},
                {"rms_px", mirror.fit.rms_px},
                {"frames_used", det.views.size()},
                {"rejected", det.rejected}};
  if (!m.truth.is_null()) {
    const optics::Pose t = true_pose(m, "/hmd_from_mirror");
    const optics::Vec3 n = t.linear().col(2);
    r.document["error_vs_truth"] = {
        {"center_mm", (c - t.translation()).norm()},
        {"tilt_deg", mirror.tilt_deg - std::atan2(n.x(), n.z()) * 180.0 / std::numbers::pi},
        {"normal_deg", std::acos(std::clamp(n.dot(mirror.hmd_from_mirror.linear().col(2)), -1.0, 1.0)) * 180.0 /
                           std::numbers::pi}};
  }
  r.add("mirror centre %.4f, %.4f, %.4f mm (1σ %.4f, %.4f, %.4f), tilt %.4f° (1σ %.4f), roll %.4f° (1σ %.4f); "
        "RMS %.4f px",
        c.x(), c.y(), c.z(), mirror.center_sd_mm.x(), mirror.center_sd_mm.y(), mirror.center_sd_mm.z(),
        mirror.tilt_deg, mirror.tilt_sd_deg, mirror.roll_deg, mirror.roll_sd_deg, mirror.fit.rms_px);
  if (r.document.contains("error_vs_truth"))
    r.add("vs truth: centre %.4f mm, tilt %+.4f deg, normal %.4f deg",
          r.document["error_vs_truth"]["center_mm"].get<double>(),
          r.document["error_vs_truth"]["tilt_deg"].get<double>(),
          r.document["error_vs_truth"]["normal_deg"].get<double>());
  r.write(o.output);
  return r;
}

std::pair<optics::Pose, Eigen::Matrix<double, 6, 6>> read_camera_pose(const std::string& path) {
  const core::JsonDocument doc = core::JsonDocument::from_file(path);
  core::ObjectReader r(doc, "");
  if (r.string("format") != "hmdsim.camera-pose/1")
    r.fail("format", "expected \"hmdsim.camera-pose/1\" (the output of hmdsim calibrate camera-pose -o)");
  r.value("hmd_from_camera");
  const optics::Pose pose = sim::read_pose(doc, r.child("hmd_from_camera"));
  const std::vector<double> cov = r.numbers("covariance");
  if (cov.size() != 36) r.fail("covariance", "expected 36 numbers (a 6x6 matrix, row-major)");
  Eigen::Matrix<double, 6, 6> c;
  for (int i = 0; i < 36; ++i) c(i / 6, i % 6) = cov[i];
  return {pose, c};
}

optics::Pose read_step_pose(const std::string& path, const std::string& format, const std::string& pointer) {
  const core::JsonDocument doc = core::JsonDocument::from_file(path);
  if (!doc.root().is_object() || !doc.root().contains("format") || !doc.root()["format"].is_string())
    doc.fail("/format", "expected \"" + format + "\"");
  if (const std::string found = doc.root()["format"].get<std::string>(); found != format)
    doc.fail("/format", "expected \"" + format + "\", found " + core::quoted(found));
  if (!doc.root().contains(pointer.substr(1))) doc.fail(pointer, "missing");
  return sim::read_pose(doc, pointer);
}

optics::Pose read_mirror_pose(const std::string& path) {
  return read_step_pose(path, "hmdsim.mirror-pose/1", "/hmd_from_mirror");
}

}  // namespace hmd::workflow
