#include "hmd/workflow/camera_step.hpp"

#include <filesystem>

#include "frames.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/sim/capture_set.hpp"

namespace hmd::workflow {
namespace {

namespace fs = std::filesystem;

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

nlohmann::json document(const calib::CameraCalibration& c, const detail::Detections& det,
                        const sim::PlanarTarget& target, const nlohmann::json& truth) {
  nlohmann::json stddev, per_view = nlohmann::json::array();
  for (size_t i = 0; i < calib::kIntrinsicNames.size(); ++i) stddev[calib::kIntrinsicNames[i]] = c.stddev[i];
  for (size_t v = 0; v < det.views.size(); ++v)
    per_view.push_back({{"image", det.used[v]},
                        {"rms_px", c.view_rms_px[v]},
                        {"camera_from_target", sim::pose_json(c.camera_from_target[v])}});
  nlohmann::json doc = sim::camera_json(c.camera);
  doc["format"] = "hmdsim.camera-calibration/1";
  doc["stddev"] = stddev;
  doc["covariance"] = std::vector<double>(c.covariance.data(), c.covariance.data() + 81);  // symmetric
  doc["rms_px"] = c.rms_px;
  doc["target"] = sim::target_json(target);
  doc["views"] = per_view;
  doc["rejected"] = det.rejected;
  doc["iterations"] = c.iterations;
  doc["seconds"] = c.seconds;
  if (!truth.is_null()) doc["error_vs_truth"] = truth_errors(c.camera, truth);
  return doc;
}

void summarise(CameraStepReport& r, size_t images) {
  const calib::CameraCalibration& c = r.fit;
  r.add("%zu of %zu views used; reprojection RMS %.4f px; %d iterations, %.2f s", c.view_rms_px.size(), images,
        c.rms_px, c.iterations, c.seconds);
  r.add("fx %.3f ± %.3f  fy %.3f ± %.3f  cx %.3f ± %.3f  cy %.3f ± %.3f px", c.camera.fx, c.stddev[0], c.camera.fy,
        c.stddev[1], c.camera.cx, c.stddev[2], c.camera.cy, c.stddev[3]);
  const optics::Distortion& d = c.camera.distortion;
  r.add("k1 %.5f ± %.5f  k2 %.5f ± %.5f  k3 %.5f ± %.5f  p1 %.6f ± %.6f  p2 %.6f ± %.6f", d.k1, c.stddev[4], d.k2,
        c.stddev[5], d.k3, c.stddev[6], d.p1, c.stddev[7], d.p2, c.stddev[8]);
  if (r.document.contains("error_vs_truth")) {
    const nlohmann::json& e = r.document["error_vs_truth"];
    r.add("vs truth: fx %+.4f %%  fy %+.4f %%  cx %+.3f px  cy %+.3f px", e["fx_percent"].get<double>(),
          e["fy_percent"].get<double>(), e["cx_px"].get<double>(), e["cy_px"].get<double>());
  }
  for (const nlohmann::json& j : r.document["rejected"])
    r.add("  not used: %s: %s", j["image"].get<std::string>().c_str(), j["reason"].get<std::string>().c_str());
}

}  // namespace

CameraStepReport calibrate_camera_step(const CameraStepOptions& o) {
  // A capture set (a directory with capture.json) or images with the target.
  std::vector<std::string> images = o.inputs;
  sim::PlanarTarget target;
  nlohmann::json truth;
  if (o.inputs.size() == 1 && fs::is_directory(o.inputs[0])) {
    const sim::CaptureManifest m = detail::read_set(o.inputs[0], "camera");
    if (o.target) throw ParameterError("target", m.file + " gives the target; leave it out for a capture set");
    images = m.images;
    target = m.target;
    truth = m.truth;
  } else {
    if (!o.target) throw ParameterError("target", "give the target the images show");
    target = *o.target;
  }
  const detail::Detections det = detail::detect_in_images(images, target);
  if (det.views.size() < 3)
    throw InputError("calibrate camera: the " + target.describe() + " was found in " +
                     std::to_string(det.views.size()) + " of " + std::to_string(images.size()) +
                     " images; at least 3 are needed (check the target's pattern and grid)");
  calib::CameraCalibrationOptions options;
  options.tangential = o.tangential;
  options.k3 = o.k3;
  CameraStepReport r;
  r.fit = calib::calibrate_camera(det.views, target, det.size.width, det.size.height, options);
  r.document = document(r.fit, det, target, truth);
  if (!o.overlay.empty()) {
    fs::create_directories(o.overlay);
    for (size_t v = 0; v < det.views.size(); ++v)
      detail::draw_view(det.used[v], det.views[v], calib::reproject(r.fit.camera, r.fit.camera_from_target[v], target),
                        detail::overlay_path(o.overlay, det.used[v]));
  }
  summarise(r, images.size());
  r.write(o.output);
  return r;
}

optics::Camera read_camera_calibration(const std::string& path, Eigen::Matrix<double, 9, 9>* covariance) {
  const core::JsonDocument doc = core::JsonDocument::from_file(path);
  core::ObjectReader r(doc, "");
  if (r.string("format") != "hmdsim.camera-calibration/1")
    r.fail("format", "expected \"hmdsim.camera-calibration/1\" (the output of hmdsim calibrate camera -o)");
  const std::vector<double> res = r.numbers("resolution_px");
  if (res.size() != 2 || !(res[0] >= 1 && res[1] >= 1)) r.fail("resolution_px", "expected [width, height]");
  optics::Camera c;
  c.width = static_cast<int>(res[0]);
  c.height = static_cast<int>(res[1]);
  r.value("intrinsics");
  core::ObjectReader in(doc, r.child("intrinsics"));
  c.fx = in.number("fx");
  c.fy = in.number("fy");
  c.cx = in.number("cx");
  c.cy = in.number("cy");
  in.finish();
  r.value("distortion");
  core::ObjectReader d(doc, r.child("distortion"));
  c.distortion = {d.number("k1"), d.number("k2"), d.number("k3"), d.number("p1"), d.number("p2")};
  d.finish();
  if (const std::string why = c.validate(); !why.empty()) r.fail("intrinsics", why);
  if (covariance) {
    const std::vector<double> v = r.numbers("covariance");
    if (v.size() != 81) r.fail("covariance", "expected 81 numbers (a 9x9 matrix, row-major)");
    for (int i = 0; i < 81; ++i) (*covariance)(i / 9, i % 9) = v[i];
  }
  return c;
}


}  // namespace hmd::workflow
