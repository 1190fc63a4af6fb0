#include "hmd/sim/built_headset.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "hmd/core/error.hpp"
#include "hmd/core/random.hpp"
#include "hmd/sim/scene_file.hpp"

namespace hmd::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// The tolerances as (key, member) pairs: one list for reading, writing and validating.
std::vector<std::pair<const char*, double HeadsetTolerances::*>> fields() {
  return {{"lens_decenter_mm", &HeadsetTolerances::lens_decenter_mm},
          {"lens_axial_mm", &HeadsetTolerances::lens_axial_mm},
          {"lens_tilt_deg", &HeadsetTolerances::lens_tilt_deg},
          {"lens_ior", &HeadsetTolerances::lens_ior},
          {"mirror_position_mm", &HeadsetTolerances::mirror_position_mm},
          {"mirror_tilt_deg", &HeadsetTolerances::mirror_tilt_deg},
          {"camera_position_mm", &HeadsetTolerances::camera_position_mm},
          {"camera_pointing_deg", &HeadsetTolerances::camera_pointing_deg},
          {"camera_fov_deg", &HeadsetTolerances::camera_fov_deg},
          {"eye_lateral_mm", &HeadsetTolerances::eye_lateral_mm},
          {"eye_vertical_mm", &HeadsetTolerances::eye_vertical_mm},
          {"eye_relief_mm", &HeadsetTolerances::eye_relief_mm}};
}

/// Deviation k of a headset: a normal truncated at ±limit σ (by rejection), from (seed, k) alone.
class Deviations {
 public:
  Deviations(std::uint64_t seed, const std::string& side, double limit)
      : seed_(seed), base_(side == "left" ? 0x6c65667400000000ull : 0x7269676874000000ull), limit_(limit) {}
  double next(double sigma) {
    core::Rng rng(seed_, base_ + key_++);  // "left" / "right" + k: one stream per eye and deviation
    if (sigma == 0.0) return 0.0;
    for (;;) {
      const double z = rng.normal();
      if (std::abs(z) <= limit_) return sigma * z;
    }
  }

 private:
  std::uint64_t seed_, base_;
  double limit_;
  std::uint64_t key_ = 0;
};

nlohmann::json vec(const Vec3& v) {
  return {v.x(), v.y(), v.z()};
}

Vec3 vec3_at(const nlohmann::json& object, const char* key) {
  const nlohmann::json& a = object.at(key);
  return {a.at(0).get<double>(), a.at(1).get<double>(), a.at(2).get<double>()};
}

}  // namespace

std::string HeadsetTolerances::validate() const {
  for (const auto& [key, member] : fields())
    if (!(std::isfinite(this->*member) && this->*member >= 0.0))
      return std::string(key) + " must be a finite 1-sigma >= 0";
  if (!(truncation_sigma >= 0.5 && truncation_sigma <= 6.0))
    return "truncation_sigma must lie within [0.5, 6]";
  return {};
}

HeadsetTolerances read_headset_tolerances(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  HeadsetTolerances t;
  for (const auto& [key, member] : fields()) {
    t.*member = r.number_or(key, t.*member);
    if (!(t.*member >= 0.0)) r.fail(key, std::string(key) + " is a 1-sigma tolerance: it must be >= 0");
  }
  t.truncation_sigma = r.number_or("truncation_sigma", t.truncation_sigma);
  if (const std::string why = t.validate(); !why.empty()) r.fail("truncation_sigma", why);
  r.finish();
  return t;
}

nlohmann::json to_json(const HeadsetTolerances& t) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [key, member] : fields()) j[key] = t.*member;
  j["truncation_sigma"] = t.truncation_sigma;
  return j;
}

HeadsetTolerances load_headset_tolerances(const std::string& path) {
  const core::JsonDocument doc = core::JsonDocument::from_file(path);
  core::ObjectReader r(doc, "");
  if (const std::string format = r.string("format"); format != kTolerancesFormat)
    r.fail("format",
           "unsupported format " + core::quoted(format) + " (this build reads " + core::quoted(kTolerancesFormat) + ")");
  r.value("tolerances");
  const HeadsetTolerances t = read_headset_tolerances(doc, r.child("tolerances"));
  r.finish();
  return t;
}

HeadsetBuilder::HeadsetBuilder(const std::string& nominal_scene, const HeadsetTolerances& tolerances)
    : tolerances_(tolerances) {
  if (const std::string why = tolerances.validate(); !why.empty())
    throw InputError("headset tolerances: " + why);
  const Scene nominal = load_scene_file(nominal_scene);  // validates the file and gives its defaults
  document_ = core::JsonDocument::from_file(nominal_scene).root();
  side_ = nominal.eye.side;
  hmd_from_camera_ = nominal.camera.hmd_from_camera;
  const Vec3 n = nominal.mirror.hmd_from_mirror.linear().col(2);
  mirror_tilt_deg_ = std::atan2(n.x(), n.z()) / kDeg;
}

BuiltHeadset HeadsetBuilder::build(std::uint64_t seed) const {
  const HeadsetTolerances& t = tolerances_;
  BuiltHeadset out;
  out.scene = document_;
  nlohmann::json& d = out.deviations;
  Deviations draw(seed, side_, t.truncation_sigma);
  // Sets scene member `path` (dotted, as --set takes it) and records it as an override.
  const auto set = [&](const std::string& path, const nlohmann::json& value) {
    nlohmann::json* node = &out.scene;
    std::size_t start = 0;
    for (std::size_t dot; (dot = path.find('.', start)) != std::string::npos; start = dot + 1)
      node = &(*node)[path.substr(start, dot - start)];
    (*node)[path.substr(start)] = value;
    out.overrides.push_back(path + "=" + value.dump());
  };
  nlohmann::json& h = out.scene["headset"];

  // The lens: decentre, axial shift, tilt and the glass batch's index.
  const Vec3 lens_shift(draw.next(t.lens_decenter_mm), draw.next(t.lens_decenter_mm),
                        draw.next(t.lens_axial_mm));
  set("headset.lens.eye_side_vertex_mm", vec(vec3_at(h["lens"], "eye_side_vertex_mm") + lens_shift));
  d["lens_vertex_mm"] = vec(lens_shift);
  for (const char* key : {"yaw_deg", "pitch_deg"}) {
    const double dev = draw.next(t.lens_tilt_deg);
    set(std::string("headset.lens.") + key, h["lens"].value(key, 0.0) + dev);
    d[std::string("lens_") + key] = dev;
  }
  const double dn = draw.next(t.lens_ior);
  set("headset.lens.ior_offset", h["lens"].value("ior_offset", 0.0) + dn);
  d["lens_ior_offset"] = dn;

  // The hot mirror: its centre and tilt (when the headset has one).
  const Vec3 mirror_shift(draw.next(t.mirror_position_mm), draw.next(t.mirror_position_mm),
                          draw.next(t.mirror_position_mm));
  const double mirror_tilt = draw.next(t.mirror_tilt_deg);
  if (h.contains("hot_mirror") && h["hot_mirror"].value("present", true)) {
    set("headset.hot_mirror.center_mm", vec(vec3_at(h["hot_mirror"], "center_mm") + mirror_shift));
    set("headset.hot_mirror.tilt_deg", mirror_tilt_deg_ + mirror_tilt);
    d["mirror_center_mm"] = vec(mirror_shift);
    d["mirror_tilt_deg"] = mirror_tilt;
  }

  // The eye camera: its centre, its aim turned about its own x and y axes, its field of view.
  const Vec3 camera_shift(draw.next(t.camera_position_mm), draw.next(t.camera_position_mm),
                          draw.next(t.camera_position_mm));
  const double about_x = draw.next(t.camera_pointing_deg), about_y = draw.next(t.camera_pointing_deg);
  const Vec3 position = vec3_at(h["camera"], "position_mm"),
             aim = vec3_at(h["camera"], "look_at_mm") - position;
  const Eigen::Matrix3d turn = (Eigen::AngleAxisd(about_x * kDeg, hmd_from_camera_.linear().col(0)) *
                                Eigen::AngleAxisd(about_y * kDeg, hmd_from_camera_.linear().col(1)))
                                   .toRotationMatrix();
  set("headset.camera.position_mm", vec(position + camera_shift));
  set("headset.camera.look_at_mm", vec(position + camera_shift + turn * aim));
  d["camera_position_mm"] = vec(camera_shift);
  d["camera_pointing_deg"] = {about_x, about_y};
  const double fov = draw.next(t.camera_fov_deg);
  if (h["camera"].contains("diagonal_fov_deg")) {
    set("headset.camera.diagonal_fov_deg", h["camera"]["diagonal_fov_deg"].get<double>() + fov);
    d["camera_fov_deg"] = fov;
  }

  // The user's eye: where the headset sits on the face.
  const Vec3 eye_shift(draw.next(t.eye_lateral_mm), draw.next(t.eye_vertical_mm), draw.next(t.eye_relief_mm));
  if (out.scene.contains("eye")) {
    set("eye.center_mm", vec(vec3_at(out.scene["eye"], "center_mm") + eye_shift));
    d["eye_center_mm"] = vec(eye_shift);
  }
  const std::string name = out.scene["name"].get<std::string>();
  out.scene["name"] = name + " (built, seed " + std::to_string(seed) + ")";
  out.scene["description"] =
      "A simulated built headset: " + name +
      " with manufacturing and fitting deviations drawn from its tolerances with seed " +
      std::to_string(seed) + " (hmdsim pipeline, docs/pipeline.md).";
  return out;
}

namespace {

/// The values of one scene, in compare_headsets' order.
std::vector<ComparedValue> values_of(const Scene& s, const std::vector<double>& wavelengths) {
  std::vector<ComparedValue> v;
  const auto add = [&](const std::string& name, const std::string& unit, double value) {
    v.push_back({name, unit, value, 0.0, 0.0});
  };
  const auto add_xyz = [&](const std::string& name, const Vec3& p) {
    add(name + " x", "mm", p.x());
    add(name + " y", "mm", p.y());
    add(name + " z", "mm", p.z());
  };
  const optics::Camera& k = s.camera.intrinsics;
  add("camera fx", "px", k.fx);
  add("camera fy", "px", k.fy);
  add("camera cx", "px", k.cx);
  add("camera cy", "px", k.cy);
  add_xyz("camera centre", s.camera.hmd_from_camera.translation());
  const Vec3 view = s.camera.hmd_from_camera.linear().col(2);
  add("camera view yaw", "deg", std::atan2(view.x(), view.z()) / kDeg);
  add("camera view pitch", "deg", std::asin(std::clamp(view.y(), -1.0, 1.0)) / kDeg);
  add_xyz("mirror centre", s.mirror.hmd_from_mirror.translation());
  const Vec3 n = s.mirror.hmd_from_mirror.linear().col(2);
  add("mirror tilt", "deg", std::atan2(n.x(), n.z()) / kDeg);
  add_xyz("lens vertex", s.lens.hmd_from_lens.translation());
  // The scene's lens axis is (−sin yaw cos pitch, −sin pitch, −cos yaw cos pitch).
  const Vec3 a = s.lens.hmd_from_lens.linear().col(2);
  add("lens yaw", "deg", std::atan2(-a.x(), -a.z()) / kDeg);
  add("lens pitch", "deg", std::asin(std::clamp(-a.y(), -1.0, 1.0)) / kDeg);
  for (const double nm : wavelengths)
    add("lens IOR at " + core::format_number(nm) + " nm", "", s.lens.optics.surfaces.at(0).medium_after.index(nm));
  add_xyz("eye centre", s.eye.center_in_hmd);
  return v;
}

}  // namespace

std::vector<ComparedValue> compare_headsets(const Scene& nominal, const Scene& truth, const Scene& recovered,
                                            const std::vector<double>& ior_wavelengths_nm) {
  std::vector<ComparedValue> out = values_of(nominal, ior_wavelengths_nm);
  const std::vector<ComparedValue> t = values_of(truth, ior_wavelengths_nm),
                                   r = values_of(recovered, ior_wavelengths_nm);
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i].truth = t[i].nominal;
    out[i].recovered = r[i].nominal;
  }
  return out;
}

}  // namespace hmd::sim
