#include "hmd/sim/geometry_json.hpp"

#include <cmath>
#include <string>

namespace hmd::sim {

nlohmann::json camera_json(const optics::Camera& c) {
  const optics::Distortion& d = c.distortion;
  return {{"resolution_px", {c.width, c.height}},
          {"intrinsics", {{"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy}}},
          {"distortion", {{"k1", d.k1}, {"k2", d.k2}, {"k3", d.k3}, {"p1", d.p1}, {"p2", d.p2}}}};
}

nlohmann::json vec3_json(const Vec3& v) {
  return nlohmann::json::array({v.x(), v.y(), v.z()});
}

nlohmann::json pose_json(const Pose& pose) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) rows.push_back({pose.linear()(i, 0), pose.linear()(i, 1), pose.linear()(i, 2)});
  const optics::Vec3& t = pose.translation();
  return {{"rotation", rows}, {"translation_mm", {t.x(), t.y(), t.z()}}};
}

Pose read_pose(const core::JsonDocument& doc, const std::string& pointer) {
  const nlohmann::json& j = doc.root().at(nlohmann::json::json_pointer(pointer));
  const auto numbers = [&](const nlohmann::json& v, const std::string& key) {
    if (!v.is_array() || v.size() != 3) doc.fail(pointer + "/" + key, "expected 3 numbers");
    Vec3 out;
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
        doc.fail(pointer + "/" + key, "expected 3 finite numbers");
      out[i] = v[i].get<double>();
    }
    return out;
  };
  if (!j.is_object() || !j.contains("rotation") || !j.contains("translation_mm"))
    doc.fail(pointer, "expected a pose {\"rotation\": [3 rows], \"translation_mm\": [x, y, z]}");
  const nlohmann::json& rows = j["rotation"];
  if (!rows.is_array() || rows.size() != 3) doc.fail(pointer + "/rotation", "expected 3 rows of 3 numbers");
  Pose pose = Pose::Identity();
  for (int i = 0; i < 3; ++i)
    pose.linear().row(i) = numbers(rows[i], "rotation/" + std::to_string(i)).transpose();
  if ((pose.linear().transpose() * pose.linear() - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
      pose.linear().determinant() < 0)
    doc.fail(pointer + "/rotation", "not a rotation (orthonormal rows, determinant +1)");
  pose.translation() = numbers(j["translation_mm"], "translation_mm");
  return pose;
}

}  // namespace hmd::sim
