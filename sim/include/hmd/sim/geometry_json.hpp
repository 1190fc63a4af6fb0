// Cameras, points and poses in the JSON forms the scene, capture and step files share
// (docs/scene-format.md, docs/calibration.md). Millimetres; rotations as 3 rows.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "hmd/core/json_reader.hpp"
#include "hmd/optics/camera.hpp"
#include "hmd/optics/frames.hpp"

namespace hmd::sim {

using optics::Pose;
using optics::Vec3;

/// The camera's intrinsics and distortion as the scene format writes them (docs/scene-format.md).
nlohmann::json camera_json(const optics::Camera& camera);
/// A point or direction as [x, y, z].
nlohmann::json vec3_json(const Vec3& v);
/// A pose as {"rotation": 3 rows, "translation_mm"}.
nlohmann::json pose_json(const Pose& pose);
/// Reads pose_json's form at `pointer`; the rotation must be orthonormal with determinant +1 (1e-6).
Pose read_pose(const core::JsonDocument& doc, const std::string& pointer);

}  // namespace hmd::sim
