#include "hmd/workflow/distortion_jobs.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "hmd/core/error.hpp"
#include "hmd/core/image_io.hpp"
#include "hmd/core/output.hpp"
#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/user_eye.hpp"

namespace hmd::workflow {
namespace {

constexpr const char* kChannels[3] = {"red", "green", "blue"};
/// The residual maps' full scale: the goal for the mesh, 0.3 arcmin.
constexpr double kMapFullScaleArcmin = 0.3;

nlohmann::json spread_json(const calib::Spread& s) {
  return {{"median", s.median}, {"p95", s.p95}, {"max", s.max}, {"count", s.count}};
}

nlohmann::json form_json(const calib::FormResidual& f) {
  nlohmann::json arcmin, px;
  for (int c = 0; c < 3; ++c) {
    arcmin[kChannels[c]] = spread_json(f.arcmin[static_cast<size_t>(c)]);
    px[kChannels[c]] = spread_json(f.px[static_cast<size_t>(c)]);
  }
  return {{"arcmin", arcmin}, {"display_px", px}, {"lateral_colour_px", spread_json(f.lateral_colour_px)}};
}

double worst(const std::array<calib::Spread, 3>& s, double calib::Spread::*field) {
  return std::max({s[0].*field, s[1].*field, s[2].*field});
}

/// A correction's EXR UV maps, one a colour (`paths`: red, green, blue): the mesh read cubically at
/// every pixel centre (a per-pixel map is not bound to the GPU's linear triangles;
/// docs/distortion.md gives both residuals); R = u, G = v, B = 1 where the pixel's nearest vertex is
/// seen through the lens.
void write_uv_maps(const std::array<std::string, 3>& paths, const gaze_lut::DisplayCorrection& c) {
  const int w = c.display_px[0], h = c.display_px[1];
  std::array<std::vector<float>, 3> rgb;
  for (std::vector<float>& map : rgb) map.resize(static_cast<size_t>(w) * h * 3);
  const gaze_lut::DisplayCorrectionQuery cubic(c, gaze_lut::MeshInterpolation::kCubic);
  const gaze_lut::CorrectionMesh& m = c.mesh;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector2d d((x + 0.5) / w, (y + 0.5) / h);
      const std::array<Eigen::Vector2d, 3> uv = cubic.uv(d);
      const gaze_lut::MeshCell cell = gaze_lut::locate_cell(m, d);
      const int i = cell.column + (cell.fx >= 0.5 ? 1 : 0), j = cell.row + (cell.fy >= 0.5 ? 1 : 0);
      const float seen = m.visible[static_cast<size_t>(j) * m.columns + i] ? 1.0f : 0.0f;
      const size_t k = 3 * (static_cast<size_t>(y) * w + x);
      for (size_t ch = 0; ch < 3; ++ch) {
        rgb[ch][k] = static_cast<float>(uv[ch].x());
        rgb[ch][k + 1] = static_cast<float>(uv[ch].y());
        rgb[ch][k + 2] = seen;
      }
    }
  for (size_t ch = 0; ch < 3; ++ch) core::write_exr_half_rgb(paths[ch], w, h, rgb[ch]);
}

}  // namespace

std::string distortion_file(const std::string& dir, const std::string& eye) {
  return dir + "/" + eye + "/distortion.json";
}

StepReport build_distortion_job(const DistortionJob& j) {
  if (const std::string why = j.options.validate(); !why.empty()) throw InputError("distortion: " + why);
  if (j.headsets.empty() || j.headsets.size() > 2)
    throw ParameterError("HEADSET", "give one headset scene, or two (one of each eye)");
  std::vector<sim::Scene> scenes;
  for (const std::string& h : j.headsets) scenes.push_back(sim::load_scene_file(h, j.overrides));
  if (scenes.size() == 2 && scenes[0].eye.side == scenes[1].eye.side)
    throw InputError(j.headsets[1] + ": /eye/side: both headsets model the " + scenes[0].eye.side +
                     " eye; give one scene of each side");
  std::vector<std::string> user_of(scenes.size());
  for (const std::string& path : j.users) {
    const sim::UserEye user = sim::read_user_file(path);
    std::size_t e = 0;
    while (e < scenes.size() && scenes[e].eye.side != user.side) ++e;
    if (e == scenes.size())
      throw InputError(path + ": /side: the user file is for the " + user.side + " eye, and no headset given models it");
    if (!user_of[e].empty())
      throw InputError(path + ": /side: a second user file for the " + user.side + " eye (the first: " + user_of[e] + ")");
    scenes[e] = sim::with_user_file(scenes[e], path);  // its errors name the file
    user_of[e] = path;
  }
  StepReport r;
  r.document["eyes"] = nlohmann::json::array();
  for (size_t e = 0; e < scenes.size(); ++e) {
    calib::DistortionBuildReport report;
    const gaze_lut::DisplayCorrection c = calib::build_display_correction(
        scenes[e], gaze_lut::headset_file_hash(j.headsets[e]), j.options, &report);
    const std::string file = distortion_file(j.output, c.eye);
    core::write_file_atomically(file, gaze_lut::encode_display_correction(c));
    std::vector<std::string> maps;
    std::array<std::string, 3> map_paths;
    for (int ch = 0; ch < 3; ++ch) {
      map_paths[static_cast<size_t>(ch)] = j.output + "/" + c.eye + "/uv_" + kChannels[ch] + ".exr";
      maps.push_back(map_paths[static_cast<size_t>(ch)]);
    }
    write_uv_maps(map_paths, c);
    const double deg = 180.0 / std::numbers::pi;
    r.document["eyes"].push_back(
        {{"eye", c.eye},
         {"headset", j.headsets[e]},
         {"user", user_of[e].empty() ? nlohmann::json(nullptr) : nlohmann::json(user_of[e])},
         {"correction", file},
         {"uv_maps", maps},
         {"fov_deg",
          {{"left", c.fov.angle_left * deg},
           {"right", c.fov.angle_right * deg},
           {"up", c.fov.angle_up * deg},
           {"down", c.fov.angle_down * deg}}},
         {"meshes", report.meshes},
         {"vertices", report.vertices},
         {"visible", report.visible},
         {"unsolved", report.unsolved},
         {"forward_nodes", report.forward_nodes},
         {"panotools_rms_arcmin", c.panotools.rms_arcmin},
         {"panotools_max_arcmin", c.panotools.max_arcmin},
         {"seconds", report.seconds}});
    r.add("wrote %s (%s eye%s%s): %dx%d mesh, %d of %d vertices seen through the lens, %d mesh%s, %.1f s",
          file.c_str(), c.eye.c_str(), user_of[e].empty() ? "" : ", the user of ", user_of[e].c_str(),
          j.options.columns, j.options.rows, report.visible, report.vertices, report.meshes,
          report.meshes == 1 ? "" : "es", report.seconds);
    r.add("  field of view: left %.2f, right %.2f, up %.2f, down %.2f deg", c.fov.angle_left * deg,
          c.fov.angle_right * deg, c.fov.angle_up * deg, c.fov.angle_down * deg);
    r.add("  Panotools fit: k = %.5f, %.5f, %.5f, %.5f; aberration %.5f, 1, %.5f; residual %.3f arcmin RMS, %.3f max",
          c.panotools.a, c.panotools.b, c.panotools.c, c.panotools.d, c.panotools.aberration[0],
          c.panotools.aberration[2], c.panotools.rms_arcmin, c.panotools.max_arcmin);
    if (report.unsolved > 0)
      r.add("  %d vertex colours beyond the lens's reach (no chief ray) continued from the solved ones", report.unsolved);
    if (report.forward_nodes > 0)
      r.add(
          "  each gaze mesh's forward map: %dx%d aims (the query inverts it where the lens's fold moves with "
          "the gaze)",
          report.forward_nodes, report.forward_nodes);
    r.add("  wrote %s/%s/uv_{red,green,blue}.exr (16-bit half: u, v, seen)", j.output.c_str(), c.eye.c_str());
  }
  return r;
}

nlohmann::json distortion_evaluation_json(const calib::DistortionEvaluation& e) {
  nlohmann::json doc = {{"mesh", form_json(e.mesh)},
                        {"mesh_cubic", form_json(e.mesh_cubic)},
                        {"panotools", form_json(e.panotools)},
                        {"regular_field",
                         {{"mesh", form_json(e.mesh_regular)},
                          {"mesh_cubic", form_json(e.mesh_cubic_regular)},
                          {"panotools", form_json(e.panotools_regular)}}},
                        {"uncorrected_lateral_colour_px", spread_json(e.uncorrected_lateral_colour_px)},
                        {"held_out_points", {e.map_columns, e.map_rows}},
                        {"gazes", e.gazes}};
  if (e.gazes > 0) {
    doc["gaze_blend"] = form_json(e.gaze_blend);
    doc["gaze_blend_cubic"] = form_json(e.gaze_blend_cubic);
    doc["gaze_static"] = form_json(e.gaze_static);
    doc["regular_field"]["gaze_blend"] = form_json(e.gaze_blend_regular);
    doc["regular_field"]["gaze_blend_cubic"] = form_json(e.gaze_blend_cubic_regular);
    doc["regular_field"]["gaze_static"] = form_json(e.gaze_static_regular);
  }
  return doc;
}

StepReport evaluate_distortion_job(const DistortionEvalJob& j) {
  if (const std::string why = j.options.validate(); !why.empty()) throw InputError("eval distortion: " + why);
  const gaze_lut::DisplayCorrection c = gaze_lut::read_display_correction(j.correction);
  sim::Scene truth = sim::load_scene_file(j.headset, j.overrides);
  if (!j.user.empty()) truth = sim::with_user_file(truth, j.user);
  if (truth.eye.side != c.eye)
    throw InputError(j.headset + ": /eye/side: the headset models the " + truth.eye.side + " eye, the correction " +
                     j.correction + " is for the " + c.eye);
  if (truth.display.width_px != c.display_px[0] || truth.display.height_px != c.display_px[1])
    throw InputError(j.headset + ": /headset/display/resolution_px: differs from the correction's " +
                     std::to_string(c.display_px[0]) + "x" + std::to_string(c.display_px[1]));
  const calib::DistortionEvaluation e = calib::evaluate_display_correction(truth, c, j.options);
  StepReport r;
  r.document = distortion_evaluation_json(e);
  r.document["correction"] = j.correction;
  r.document["headset"] = j.headset;
  r.document["user"] = j.user.empty() ? nlohmann::json(nullptr) : nlohmann::json(j.user);
  using S = calib::Spread;
  r.add("%s eye, %d held-out display points seen (of %dx%d):", c.eye.c_str(), e.mesh.arcmin[1].count, e.map_columns,
        e.map_rows);
  const auto line = [&](const char* name, const calib::FormResidual& f) {
    r.add("  %-22s %.3f arcmin p95, %.3f max (red %.3f, green %.3f, blue %.3f max); %.4f px max; lateral colour "
          "%.4f px max",
          name, worst(f.arcmin, &S::p95), worst(f.arcmin, &S::max), f.arcmin[0].max, f.arcmin[1].max, f.arcmin[2].max,
          worst(f.px, &S::max), f.lateral_colour_px.max);
  };
  line("mesh (GPU, linear):", e.mesh);
  line("mesh read cubically:", e.mesh_cubic);
  line("Panotools:", e.panotools);
  r.add("  the regular field (%d points: the view stretches at most 2x its least; beyond, it folds at the lens's edge):",
        e.mesh_regular.arcmin[1].count);
  line("mesh (GPU, linear):", e.mesh_regular);
  line("mesh read cubically:", e.mesh_cubic_regular);
  line("Panotools:", e.panotools_regular);
  r.add("  the lens's own lateral colour (one UV for all colours): %.3f px median, %.3f px max",
        e.uncorrected_lateral_colour_px.median, e.uncorrected_lateral_colour_px.max);
  if (e.gazes > 0) {
    r.add("  over %d held-out gazes:", e.gazes);
    line("gaze meshes blended:", e.gaze_blend);
    line("blended, read cubically:", e.gaze_blend_cubic);
    line("static mesh (swim):", e.gaze_static);
    line("  regular field, blended:", e.gaze_blend_regular);
    line("  regular, blended cubic:", e.gaze_blend_cubic_regular);
    line("  regular field, static:", e.gaze_static_regular);
  }
  if (!j.output.empty()) {
    core::create_output_directory(j.output);
    const int scale = 8;
    const std::string eval = j.output + "/distortion_eval.json";
    r.write(eval);
    const auto map = [&](const std::string& name, const std::vector<double>& v) {
      core::write_png_rgb8(j.output + "/" + name, e.map_columns * scale, e.map_rows * scale,
                           calib::draw_residual_map(v, e.map_columns, e.map_rows, kMapFullScaleArcmin, scale));
      r.add("wrote %s/%s (worst colour, green 0 to red at %.1f arcmin, grey: hidden by the lens)", j.output.c_str(),
            name.c_str(), kMapFullScaleArcmin);
    };
    map("mesh_residual.png", e.mesh_map_arcmin);
    map("mesh_cubic_residual.png", e.mesh_cubic_map_arcmin);
    if (e.gazes > 0) {
      map("gaze_residual.png", e.gaze_map_arcmin);
      map("gaze_cubic_residual.png", e.gaze_cubic_map_arcmin);
    }
  }
  return r;
}

}  // namespace hmd::workflow
