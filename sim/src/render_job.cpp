#include "hmd/sim/render_job.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

#include "hmd/core/error.hpp"
#include "hmd/core/image_io.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/random.hpp"

namespace hmd::sim {

nlohmann::json pupil_visibility(const Labels& labels, const std::vector<std::uint8_t>& mask) {
  const auto count = [&](MaskClass c) {
    return std::count(mask.begin(), mask.end(), static_cast<std::uint8_t>(c));
  };
  const auto seen = count(MaskClass::kPupil);
  const auto eye = seen + count(MaskClass::kIris) + count(MaskClass::kSclera);
  nlohmann::json v = {{"mask_pixels", seen}, {"eye_pixels", eye}};
  if (!labels.pupil_ellipse) {
    v["ellipse_area_px"] = nullptr;
    v["visible_fraction"] = nullptr;
    v["state"] = nullptr;
    return v;
  }
  const double area = std::numbers::pi * labels.pupil_ellipse->semi_major * labels.pupil_ellipse->semi_minor;
  const double fraction = std::min(1.0, static_cast<double>(seen) / area);
  v["ellipse_area_px"] = area;
  v["visible_fraction"] = fraction;
  v["state"] =
      fraction >= kClosedBelow
          ? (fraction < kVisibleFrom || labels.pupil_edge_hidden > 0 ? "partially_occluded" : "visible")
      : static_cast<double>(eye) < kEyeOpenFrom * area ? "closed"
                                                       : "pupil_hidden";
  return v;
}

int exposure_slices(const Scene& scene) {
  const double sweep_deg = std::hypot(scene.eye.yaw_velocity, scene.eye.pitch_velocity) *
                           (180.0 / std::numbers::pi) * scene.camera.sensor.exposure_ms * 1e-3;
  return std::min(kMaxSlices, static_cast<int>(std::ceil(sweep_deg / kSliceDeg)) | 1);
}

RenderResult render_exposure(const Scene& scene, const RenderOptions& options,
                             const RenderProgress& progress) {
  const int slices = exposure_slices(scene);
  if (slices == 1) return render(scene, options, progress);
  RenderResult out;
  std::vector<double> sum;
  for (int k = 0; k < slices; ++k) {
    Scene at = scene;
    const double t = ((k + 0.5) / slices - 0.5) * scene.camera.sensor.exposure_ms * 1e-3;
    at.eye.yaw += scene.eye.yaw_velocity * t;
    at.eye.pitch += scene.eye.pitch_velocity * t;
    RenderOptions o = options;
    o.seed = core::mix64(options.seed + static_cast<std::uint64_t>(k));  // each slice its own noise
    const RenderProgress slice_progress = [&](int done, int rows) {
      if (progress) progress(k * rows + done, slices * rows);
    };
    RenderResult r = render(at, o, slice_progress);
    if (sum.empty()) sum.assign(r.radiance.size(), 0.0);
    for (size_t i = 0; i < sum.size(); ++i) sum[i] += r.radiance[i];
    out.stats.rays += r.stats.rays;
    out.stats.shadow_rays += r.stats.shadow_rays;
    out.stats.energy_gains += r.stats.energy_gains;
    out.stats.max_throughput = std::max(out.stats.max_throughput, r.stats.max_throughput);
    out.stats.seconds += r.stats.seconds;
    out.stats.lighting_seconds += r.stats.lighting_seconds;
    if (k == slices / 2) {
      out.width = r.width;
      out.height = r.height;
      out.mask = std::move(r.mask);
    }
  }
  out.radiance.resize(sum.size());
  for (size_t i = 0; i < sum.size(); ++i) out.radiance[i] = static_cast<float>(sum[i] / slices);
  return out;
}

RenderOutputs render_frame(const Scene& scene, const RenderOptions& options, const RenderProgress& progress) {
  if (const std::string problem = options.validate(); !problem.empty()) throw InputError(problem);
  RenderOutputs out;
  out.render = render_exposure(scene, options, progress);
  out.sensor = expose(scene, out.render.radiance, options.seed);
  const RenderGeometry geometry(scene);
  out.labels = compute_labels(scene, {}, &geometry);
  nlohmann::json doc = labels_to_json(scene, out.labels);
  nlohmann::json classes = nlohmann::json::object();
  for (int c = 0; c < kMaskClassCount; ++c) classes[std::to_string(c)] = to_string(static_cast<MaskClass>(c));
  const Sensor& s = scene.camera.sensor;
  doc["render"] = {{"spp", options.spp},
                   {"seed", options.seed},
                   {"split_weight", options.split_weight},
                   {"max_depth", options.max_depth},
                   {"rays", out.render.stats.rays},
                   {"shadow_rays", out.render.stats.shadow_rays},
                   {"window", options.window[2] > 0 ? nlohmann::json(options.window) : nlohmann::json(nullptr)}};
  if (const int slices = exposure_slices(scene); slices > 1)
    doc["render"]["motion"] = {{"yaw_velocity_deg_s", scene.eye.yaw_velocity * 180.0 / std::numbers::pi},
                               {"pitch_velocity_deg_s", scene.eye.pitch_velocity * 180.0 / std::numbers::pi},
                               {"slices", slices}};
  doc["sensor"] = {{"bits", s.bits},
                   {"png_value_scale", 1 << (s.bits == 8 ? 0 : 16 - s.bits)},
                   {"exposure_ms", s.exposure_ms},
                   {"gain", s.gain},
                   {"full_well_e", s.full_well_e},
                   {"read_noise_e", s.read_noise_e},
                   {"quantum_efficiency", s.quantum_efficiency},
                   {"f_number", s.f_number},
                   {"pixel_pitch_um", s.pixel_pitch_um},
                   {"electrons_per_radiance", electrons_per_radiance(s, scene.wavelength_nm)}};
  doc["pupil"]["visibility"] = pupil_visibility(out.labels, out.render.mask);
  doc["mask_classes"] = classes;
  out.document = doc;
  return out;
}

RenderOutputs run_render_job(const Scene& scene, const RenderJob& job, const RenderProgress& progress) {
  if (const std::string problem = job.options.validate(); !problem.empty()) throw InputError(problem);
  core::create_output_directory(job.output_dir);
  RenderOutputs out = render_frame(scene, job.options, progress);
  const std::filesystem::path dir(job.output_dir);
  const int w = out.render.width, h = out.render.height;
  const std::string image = (dir / "image.png").string();
  if (out.sensor.bits == 8) {
    std::vector<std::uint8_t> pixels(out.sensor.dn.begin(), out.sensor.dn.end());
    core::write_png8(image, w, h, pixels);
  } else {
    std::vector<std::uint16_t> pixels(out.sensor.dn);
    for (std::uint16_t& p : pixels) p = static_cast<std::uint16_t>(p << (16 - out.sensor.bits));
    core::write_png16(image, w, h, pixels);
  }
  out.files.push_back(image);
  if (job.write_exr) {
    const std::string exr = (dir / "radiance.exr").string();
    core::write_exr(exr, w, h, out.render.radiance);
    out.files.push_back(exr);
  }
  const std::string mask = (dir / "mask.png").string();
  core::write_png8(mask, w, h, out.render.mask);
  out.files.push_back(mask);
  nlohmann::json& doc = out.document;
  if (job.paths_from_labels)
    core::record_paths_from_file(doc, (dir / "labels.json").string());  // before "files", which are relative already
  doc["files"] = {{"image", "image.png"}, {"mask", "mask.png"}};
  if (job.mask_preview) {
    std::vector<std::uint8_t> rgb;
    rgb.reserve(3 * out.render.mask.size());
    for (std::uint8_t c : out.render.mask)
      for (std::uint8_t v : mask_class_rgb(static_cast<MaskClass>(c))) rgb.push_back(v);
    const std::string preview = (dir / "mask_preview.png").string();
    core::write_png_rgb8(preview, w, h, rgb);
    out.files.push_back(preview);
    doc["files"]["mask_preview"] = "mask_preview.png";
  }
  if (job.write_exr) doc["files"]["radiance"] = "radiance.exr";
  for (const auto& [key, value] : job.annotations.items()) doc[key] = value;
  if (job.more_files) job.more_files(out);
  const std::string labels = (dir / "labels.json").string();
  core::write_file_atomically(labels, doc.dump(2) + "\n");
  out.files.push_back(labels);
  return out;
}

}  // namespace hmd::sim
