#include "hmd/workflow/lens_holder_step.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "frames.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/sim/capture_set.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/tracking/overlay.hpp"
#include "hmd/workflow/camera_step.hpp"
#include "hmd/workflow/pose_steps.hpp"

namespace hmd::workflow {
namespace {

namespace fs = std::filesystem;
using sim::vec3_json;
constexpr double kDeg = 180.0 / std::numbers::pi;

nlohmann::json ellipse_json(const tracking::EllipseFit& fit) {
  if (!fit.ellipse) return {{"problem", fit.problem}};
  const optics::Ellipse& e = *fit.ellipse;
  return {{"center_px", {e.center.x(), e.center.y()}},
          {"semi_axes_px", {e.semi_major, e.semi_minor}},
          {"angle_deg", e.angle * 180.0 / std::numbers::pi},  // (a·180)/π: · kDeg rounds differently
          {"eccentricity", std::sqrt(1.0 - (e.semi_minor * e.semi_minor) / (e.semi_major * e.semi_major))}};
}

/// The first frame with the edge points used (green) and the fitted ring's circles (red).
void draw_ring(const std::string& path, const cv::Mat& first, const calib::HolderView& view,
               const calib::LensHolderFit& fit) {
  cv::Mat rgb;
  cv::cvtColor(first, rgb, cv::COLOR_GRAY2RGB);
  for (const std::vector<calib::EdgePoint>* points : {&fit.inner, &fit.outer})
    for (const calib::EdgePoint& e : *points)
      cv::circle(rgb,
                 cv::Point(static_cast<int>(std::lround(e.pixel.x() * 16)), static_cast<int>(std::lround(e.pixel.y() * 16))),
                 16, {0, 255, 0}, 1, cv::LINE_AA, 4);
  for (const double radius : {view.inner_radius, view.outer_radius}) {
    std::vector<cv::Point> curve;
    for (const optics::Vec2& p : calib::project_ring(view, fit.lens, radius, 720))
      curve.emplace_back(static_cast<int>(std::lround(p.x() * 16)), static_cast<int>(std::lround(p.y() * 16)));
    cv::polylines(rgb, curve, true, {255, 0, 0}, 1, cv::LINE_AA, 4);
  }
  tracking::write_png(path, rgb);
}

nlohmann::json document(const calib::LensHolderFit& fit, const calib::HolderView& view, const sim::CaptureManifest& m) {
  const optics::Vec3 centre = fit.lens.ring_center(view.face_z);
  nlohmann::json ellipses;
  for (int c = 0; c < 2; ++c)
    ellipses[c == 0 ? "inner" : "outer"] = {{"measured", ellipse_json(fit.ellipses[c].measured)},
                                            {"synthesised", ellipse_json(fit.ellipses[c].synthesised)}};
  nlohmann::json doc = {
      {"format", "hmdsim.lens-holder/1"},
      {"hmd_from_lens", sim::pose_json(fit.lens.hmd_from_lens())},
      {"scene_lens",
       {{"eye_side_vertex_mm", vec3_json(fit.lens.vertex)}, {"yaw_deg", fit.lens.yaw * kDeg}, {"pitch_deg", fit.lens.pitch * kDeg}}},
      {"ring_center_mm", vec3_json(centre)},
      {"ring_axis", vec3_json(fit.lens.axis())},
      {"ring_center_sd_mm", vec3_json(fit.ring_center_sd_mm)},
      {"vertex_sd_mm", vec3_json(fit.vertex_sd_mm)},
      {"yaw_sd_deg", fit.yaw_sd_deg},
      {"pitch_sd_deg", fit.pitch_sd_deg},
      {"rms_px", fit.rms_px},
      {"edge_points", {{"inner", fit.inner_points}, {"outer", fit.outer_points}, {"rejected", fit.rejected_points}}},
      {"ellipses", ellipses},
      {"syntheses", fit.syntheses},
      {"seconds", fit.seconds},
      {"frames", m.images.size()}};
  if (!m.truth.is_null()) {
    const core::JsonDocument truth_doc = core::JsonDocument::from_text(m.truth.dump(), m.file + " (truth)");
    const calib::LensPlacement t = calib::LensPlacement::from_pose(sim::read_pose(truth_doc, "/hmd_from_lens"));
    doc["error_vs_truth"] = {{"ring_center_mm", (centre - t.ring_center(view.face_z)).norm()},
                             {"vertex_mm", (fit.lens.vertex - t.vertex).norm()},
                             {"tilt_deg", std::acos(std::clamp(fit.lens.axis().dot(t.axis()), -1.0, 1.0)) * kDeg},
                             {"yaw_deg", (fit.lens.yaw - t.yaw) * kDeg},
                             {"pitch_deg", (fit.lens.pitch - t.pitch) * kDeg}};
  }
  return doc;
}

}  // namespace

LensHolderReport calibrate_lens_holder_step(const LensHolderStepOptions& o) {
  calib::HolderView view;
  view.camera = read_camera_calibration(o.camera);
  view.hmd_from_camera = read_camera_pose(o.camera_pose).first;
  view.hmd_from_mirror = read_mirror_pose(o.mirror);
  const sim::Scene nominal = sim::load_scene_file(o.nominal, o.overrides);
  view.face_z = nominal.holder.display_face_z;
  view.inner_radius = nominal.holder.ring_inner_radius;
  view.outer_radius = nominal.holder.ring_outer_radius;
  const sim::CaptureManifest m = detail::read_set(o.capture, "lens-holder");
  std::vector<calib::EdgePoint> edges;
  cv::Mat first;
  for (const std::string& image : m.images) {
    const cv::Mat frame = detail::load_frame_for(image, view.camera, "the calibrated camera's resolution is");
    cv::Mat grey;
    frame.convertTo(grey, CV_8U, 255.0);
    const std::vector<calib::EdgePoint> found = calib::ring_edge_points(grey);
    if (found.empty())
      throw InputError(image + ": no bright region of 500 px or more: the reflective ring is not in the image");
    edges.insert(edges.end(), found.begin(), found.end());
    if (first.empty()) first = grey;
  }
  LensHolderReport r;
  r.fit = calib::fit_lens_holder(edges, view, calib::LensPlacement::from_pose(nominal.lens.hmd_from_lens));
  const calib::LensHolderFit& fit = r.fit;
  if (!o.overlay.empty()) {
    fs::create_directories(o.overlay);
    draw_ring(detail::overlay_path(o.overlay, m.images[0]), first, view, fit);
  }
  r.document = document(fit, view, m);
  const optics::Vec3 centre = fit.lens.ring_center(view.face_z);
  r.add("lens holder: ring centre %.4f, %.4f, %.4f mm (1σ %.4f, %.4f, %.4f), yaw %.4f° (1σ %.4f), pitch %.4f° "
        "(1σ %.4f); lens vertex %.4f, %.4f, %.4f mm; RMS %.3f px over %d + %d edge points (%d rejected), %.2f s",
        centre.x(), centre.y(), centre.z(), fit.ring_center_sd_mm.x(), fit.ring_center_sd_mm.y(),
        fit.ring_center_sd_mm.z(), fit.lens.yaw * kDeg, fit.yaw_sd_deg, fit.lens.pitch * kDeg, fit.pitch_sd_deg,
        fit.lens.vertex.x(), fit.lens.vertex.y(), fit.lens.vertex.z(), fit.rms_px, fit.inner_points, fit.outer_points,
        fit.rejected_points, fit.seconds);
  if (r.document.contains("error_vs_truth"))
    r.add("vs truth: ring centre %.4f mm, tilt %.4f deg, lens vertex %.4f mm",
          r.document["error_vs_truth"]["ring_center_mm"].get<double>(),
          r.document["error_vs_truth"]["tilt_deg"].get<double>(), r.document["error_vs_truth"]["vertex_mm"].get<double>());
  r.write(o.output);
  return r;
}

optics::Pose read_lens_holder_pose(const std::string& path) {
  return read_step_pose(path, "hmdsim.lens-holder/1", "/hmd_from_lens");
}

}  // namespace hmd::workflow
