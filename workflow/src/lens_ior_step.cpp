#include "hmd/workflow/lens_ior_step.hpp"

#include <cmath>
#include <filesystem>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "frames.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/sim/ior_bench.hpp"
#include "hmd/sim/system_file.hpp"
#include "hmd/tracking/eye_image.hpp"
#include "hmd/tracking/overlay.hpp"
#include "hmd/workflow/camera_step.hpp"

namespace hmd::workflow {
namespace {

namespace fs = std::filesystem;

/// Each view with its measured ring edges (green) and those the fitted IOR synthesises (red, drawn
/// 2 px further out so both show), about the principal point.
void draw_rings(const std::string& dir, const sim::CaptureManifest& m, const std::vector<calib::IorView>& views,
                const optics::System& lens, const optics::Camera& camera, double ior) {
  fs::create_directories(dir);
  const optics::Chain chain = sim::bench_lens(lens, m.wavelength_nm, ior);
  for (size_t k = 0; k < views.size(); ++k) {
    cv::Mat grey, rgb;
    tracking::load_eye_image(m.images[k]).convertTo(grey, CV_8U, 255.0);
    cv::cvtColor(grey, rgb, cv::COLOR_GRAY2RGB);
    const cv::Point centre(static_cast<int>(std::lround(camera.cx * 16)), static_cast<int>(std::lround(camera.cy * 16)));
    for (size_t e = 0; e < views[k].measured_px.size(); ++e) {
      cv::circle(rgb, centre, static_cast<int>(std::lround(views[k].measured_px[e] * 16)), {0, 255, 0}, 1,
                 cv::LINE_AA, 4);
      if (const std::optional<double> r = calib::model_ring_radius(views[k].bench, lens, chain, static_cast<int>(e)))
        cv::circle(rgb, centre, static_cast<int>(std::lround((*r + 2.0) * 16)), {255, 0, 0}, 1, cv::LINE_AA, 4);
    }
    tracking::write_png(detail::overlay_path(dir, m.images[k]), rgb);
  }
}

}  // namespace

LensIorReport calibrate_lens_ior_step(const LensIorStepOptions& o) {
  if (const std::string why = o.fit.validate(); !why.empty()) throw InputError("calibrate ior: " + why);
  const optics::Camera camera = read_camera_calibration(o.camera);
  const optics::System lens = sim::load_system_file(o.lens);
  if (lens.surfaces.size() != 2)
    throw InputError(o.lens + ": the IOR step fits a singlet (two surfaces); this lens has " +
                     std::to_string(lens.surfaces.size()));
  const sim::CaptureManifest m = detail::read_set(o.capture, "ior");
  std::vector<calib::IorView> views;
  nlohmann::json per_view = nlohmann::json::array();
  for (size_t k = 0; k < m.images.size(); ++k) {
    const cv::Mat frame = detail::load_frame_for(m.images[k], camera, "the calibrated camera's resolution is");
    cv::Mat grey;
    frame.convertTo(grey, CV_8U, 255.0);
    calib::IorView v;
    v.bench.camera = camera;
    v.bench.camera_distance = m.camera_distance;
    v.bench.ring_radii = m.ring_radii;
    v.bench.pattern_distance = m.pattern_distances[k];
    v.measured_px = calib::measure_ring_radii(grey, camera);
    per_view.push_back(
        {{"image", m.images[k]}, {"pattern_distance_mm", m.pattern_distances[k]}, {"edges_px", v.measured_px}});
    views.push_back(v);
  }
  LensIorReport r;
  r.fit = calib::fit_lens_ior(views, lens, m.wavelength_nm, o.fit);
  const calib::IorFit& fit = r.fit;
  if (!o.overlay.empty()) draw_rings(o.overlay, m, views, lens, camera, fit.ior);
  r.document = {{"format", "hmdsim.lens-ior/1"},
                {"wavelength_nm", m.wavelength_nm},
                {"ior", fit.ior},
                {"ior_sd", fit.stddev},
                {"medium", {{"model", "constant"}, {"n", fit.ior}}},
                {"rms_px", fit.rms_px},
                {"edges_matched", fit.edges},
                {"evaluations", fit.evaluations},
                {"seconds", fit.seconds},
                {"views", per_view}};
  if (!m.truth.is_null()) r.document["error_vs_truth"] = fit.ior - m.truth.at("lens_ior").get<double>();
  r.add("IOR %.5f ± %.5f at %.4g nm; %d ring edges, RMS %.4f px; %d evaluations, %.2f s", fit.ior, fit.stddev,
        m.wavelength_nm, fit.edges, fit.rms_px, fit.evaluations, fit.seconds);
  if (r.document.contains("error_vs_truth")) r.add("vs truth: %+.5f", r.document["error_vs_truth"].get<double>());
  r.write(o.output);
  return r;
}

std::pair<double, double> read_lens_ior(const std::string& path) {
  const core::JsonDocument doc = core::JsonDocument::from_file(path);
  core::ObjectReader r(doc, "");
  if (r.string("format") != "hmdsim.lens-ior/1") r.fail("format", "expected \"hmdsim.lens-ior/1\"");
  return {r.number("wavelength_nm"), r.number("ior")};
}

}  // namespace hmd::workflow
