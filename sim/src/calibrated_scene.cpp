#include "hmd/sim/calibrated_scene.hpp"

#include <cmath>
#include <filesystem>
#include <numbers>

#include "hmd/core/error.hpp"
#include "hmd/sim/capture_set.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/sim/scene_file.hpp"

namespace hmd::sim {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = 180.0 / std::numbers::pi;

nlohmann::json vec(const Vec3& v) {
  return {v.x(), v.y(), v.z()};
}

}  // namespace

nlohmann::json lens_medium_json(const std::vector<std::pair<double, double>>& ior) {
  if (ior.size() == 1) return {{"model", "constant"}, {"n", ior[0].second}};
  if (ior.size() != 2 || ior[0].first == ior[1].first)
    throw InputError("the lens medium needs the IOR at one wavelength or at two different ones");
  const double x0 = std::pow(ior[0].first * 1e-3, -2), x1 = std::pow(ior[1].first * 1e-3, -2);
  const double b = (ior[0].second - ior[1].second) / (x0 - x1);
  return {{"model", "cauchy"}, {"A", ior[0].second - b * x0}, {"B_um2", b}, {"C_um4", 0.0}};
}

void write_calibrated_scene(const std::string& nominal, const HeadsetCalibration& c,
                            const std::string& output) {
  nlohmann::json s = core::JsonDocument::from_file(nominal).root();
  const fs::path from = fs::path(nominal).parent_path();
  std::vector<std::string> done;
  nlohmann::json& h = s["headset"];
  if (c.camera) {
    const nlohmann::json cam = camera_json(*c.camera);
    h["camera"].erase("diagonal_fov_deg");
    for (const char* key : {"resolution_px", "intrinsics", "distortion"}) h["camera"][key] = cam[key];
    done.push_back("camera intrinsics");
  }
  if (c.hmd_from_camera) {
    const Pose& p = *c.hmd_from_camera;
    h["camera"]["position_mm"] = vec(p.translation());
    h["camera"]["look_at_mm"] = vec(p.translation() + 40.0 * p.linear().col(2));
    h["camera"]["up"] = vec(-p.linear().col(1));
    done.push_back("camera pose");
  }
  if (c.hmd_from_mirror) {
    const Vec3 n = c.hmd_from_mirror->linear().col(2);
    h["hot_mirror"]["center_mm"] = vec(c.hmd_from_mirror->translation());
    h["hot_mirror"]["tilt_deg"] = std::atan2(n.x(), n.z()) * kDeg;
    done.push_back("mirror pose");
  }
  if (c.lens_system_file) {
    // Relative to the nominal's folder, as every other file the document names until it is written.
    h["lens"]["system"] =
        fs::relative(fs::absolute(*c.lens_system_file), fs::absolute(from)).generic_string();
    done.push_back("lens profile");
  }
  if (c.hmd_from_lens) {
    // The scene places the lens by R = Ry(180° + yaw)·Rx(pitch): its axis is
    // (−sin yaw cos pitch, −sin pitch, −cos yaw cos pitch).
    const Vec3 a = c.hmd_from_lens->linear().col(2);
    h["lens"]["eye_side_vertex_mm"] = vec(c.hmd_from_lens->translation());
    h["lens"]["yaw_deg"] = std::atan2(-a.x(), -a.z()) * kDeg;
    h["lens"]["pitch_deg"] = std::asin(std::clamp(-a.y(), -1.0, 1.0)) * kDeg;
    done.push_back("lens pose");
  }
  if (!c.lens_ior.empty()) {
    h["lens"]["medium"] = lens_medium_json(c.lens_ior);
    h["lens"].erase("ior_offset");  // the measured medium replaces the glass and its batch offset
    done.push_back("lens IOR");
  }
  if (c.eye_center && !c.user) {
    s["eye"]["center_mm"] = vec(*c.eye_center);
    done.push_back("eye position");
  }
  if (c.user) {
    const Eye nominal_eye = load_scene_file(nominal).eye;
    if (c.user->side != nominal_eye.side)
      throw InputError("the user file is for the " + c.user->side + " eye, " + nominal + " models the " +
                       nominal_eye.side);
    nlohmann::json& e = s["eye"];
    e["center_mm"] = vec(c.user->eye_center_in_hmd);
    e["kappa_horizontal_deg"] = c.user->kappa_horizontal_deg;
    e["kappa_vertical_deg"] = c.user->kappa_vertical_deg;
    e["cornea_anterior_radius_mm"] = c.user->cornea_radius_mm;
    e["cornea_conic"] = c.user->cornea_conic;
    e["apex_distance_mm"] = c.user->apex_distance_mm;
    // The eyeball's radius moves with the apex distance (as with_user).
    e["eyeball_radius_mm"] = nominal_eye.eyeball_radius + c.user->apex_distance_mm - nominal_eye.apex_distance;
    done.push_back("the user's eye (kappa, cornea, apex distance, eye position)");
  }
  std::string what;
  for (size_t i = 0; i < done.size(); ++i) what += (i ? ", " : "") + done[i];
  // A calibrated file calibrated again (the user put into it) keeps its name and its history.
  const std::string name = s["name"].get<std::string>(), suffix = " (calibrated)";
  const bool again = name.size() >= suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
  const std::string recovered = "Calibrated by hmdsim from " + fs::path(nominal).filename().string() + ": " +
                                (what.empty() ? "nothing" : what) + " recovered from captures (docs/calibration.md).";
  if (!again) s["name"] = name + suffix;
  s["description"] = again ? s.value("description", std::string()) + " " + recovered : recovered;
  write_scene_file(s, nominal, output);
}

}  // namespace hmd::sim
