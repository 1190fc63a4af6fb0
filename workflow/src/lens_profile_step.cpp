#include "hmd/workflow/lens_profile_step.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/sim/capture_set.hpp"
#include "hmd/sim/point_cloud.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/workflow/pose_steps.hpp"

namespace hmd::workflow {
namespace {

namespace fs = std::filesystem;
using sim::vec3_json;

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

nlohmann::json document(const LensProfileStepOptions& o, const calib::LensProfileFit& fit) {
  const optics::Vec3 vertex = fit.hmd_from_lens.translation(), axis = fit.hmd_from_lens.linear().col(2);
  nlohmann::json doc = {{"format", "hmdsim.lens-profile/1"},
                        {"cloud", o.cloud},
                        {"hmd_from_lens", sim::pose_json(fit.hmd_from_lens)},
                        {"centroid_mm", vec3_json(fit.centroid_in_hmd)},
                        {"pca_axis", vec3_json(fit.pca_axis_in_hmd)},
                        {"eye_side_vertex_mm", vec3_json(vertex)},
                        {"axis", vec3_json(axis)},
                        {"thickness_mm", fit.system.surfaces[0].thickness},
                        {"eye_side", surface_json(fit.eye_side)},
                        {"display_side", surface_json(fit.display_side)},
                        {"outliers", fit.outliers},
                        {"seconds", fit.seconds}};
  if (!o.truth.empty()) {
    const sim::Scene truth = sim::load_scene_file(o.truth, o.overrides);
    const std::array<double, 2> rms = calib::surface_rms_error_um(fit, truth.lens);
    const optics::Vec3 true_axis = truth.lens.hmd_from_lens.linear().col(2);
    doc["error_vs_truth"] = {
        {"eye_side_rms_um", rms[0]},
        {"display_side_rms_um", rms[1]},
        {"vertex_mm", (vertex - truth.lens.hmd_from_lens.translation()).norm()},
        {"axis_deg", std::acos(std::clamp(axis.dot(true_axis), -1.0, 1.0)) * 180.0 / std::numbers::pi}};
  }
  return doc;
}

}  // namespace

LensProfileReport calibrate_lens_profile_step(const LensProfileStepOptions& o) {
  if (const std::string why = o.fit.validate(); !why.empty()) throw InputError("calibrate lens-profile: " + why);
  if (!o.report.empty() && o.output.empty())
    throw ParameterError("report", "give the output too (the report names the lens system file)");
  LensProfileReport r;
  r.fit = calib::fit_lens_profile(sim::read_point_cloud(o.cloud), o.fit);
  const calib::LensProfileFit& fit = r.fit;
  r.document = document(o, fit);
  if (!o.output.empty()) {
    core::write_file_atomically(o.output,
                                calib::lens_system_json(fit, "lens fitted to " + fs::path(o.cloud).filename().string()));
    r.document["output"] = o.output;
  }
  if (!o.report.empty()) {
    // The system file as seen from the report's directory, so the pair can move together.
    r.document["system_file"] =
        fs::relative(fs::absolute(o.output), fs::absolute(fs::path(o.report).parent_path())).generic_string();
    core::write_file_atomically(o.report, r.document.dump(2) + "\n");
  }
  const optics::Vec3 vertex = fit.hmd_from_lens.translation(), axis = fit.hmd_from_lens.linear().col(2);
  for (const auto* s : {&fit.eye_side, &fit.display_side})
    r.add("%s: R %.4f mm, k %.5f, %zu terms; %d points, RMS %.2f um (paper's quadratic profile: %.1f um)",
          s == &fit.eye_side ? "eye side    " : "display side", s->radius, s->conic, s->coefficients.size(),
          s->points, s->rms_um, s->polynomial_rms_um);
  r.add("thickness %.4f mm; eye-side vertex %.4f, %.4f, %.4f mm; axis %.5f, %.5f, %.5f; %d outliers; %.2f s",
        fit.system.surfaces[0].thickness, vertex.x(), vertex.y(), vertex.z(), axis.x(), axis.y(), axis.z(),
        fit.outliers, fit.seconds);
  if (r.document.contains("error_vs_truth")) {
    const nlohmann::json& e = r.document["error_vs_truth"];
    r.add("vs truth: surface RMS %.2f / %.2f um, vertex %.4f mm, axis %.4f deg", e["eye_side_rms_um"].get<double>(),
          e["display_side_rms_um"].get<double>(), e["vertex_mm"].get<double>(), e["axis_deg"].get<double>());
  }
  if (!o.output.empty()) r.lines.push_back("wrote " + o.output);
  return r;
}

ProfiledLens read_lens_profile_report(const std::string& path) {
  {
    const core::JsonDocument doc = core::JsonDocument::from_file(path);
    if (doc.root().is_object() && doc.root().contains("format") && doc.root()["format"] == "hmdsim.system/1")
      doc.fail("/format", "a lens system file (calibrate lens-profile -o); give the fit's report instead "
                          "(calibrate lens-profile --report; lens_report.json in calibrate all's folder)");
  }
  ProfiledLens lens;
  lens.hmd_from_lens = read_step_pose(path, "hmdsim.lens-profile/1", "/hmd_from_lens");
  const core::JsonDocument doc = core::JsonDocument::from_file(path);
  if (!doc.root().contains("system_file") || !doc.root()["system_file"].is_string())
    doc.fail("/system_file", "the report names no lens system file (run calibrate lens-profile with -o)");
  lens.system_file = (fs::path(path).parent_path() / doc.root()["system_file"].get<std::string>()).string();
  return lens;
}

}  // namespace hmd::workflow
