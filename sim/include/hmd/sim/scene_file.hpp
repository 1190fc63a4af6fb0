// Loading scene files: strict validation, paths relative to the scene file, and `--set` overrides.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmd/sim/scene.hpp"

namespace hmd::sim {

inline constexpr const char* kSceneFormat = "hmdsim.scene/1";

/// Loads a scene. Each override is "key.path=value" (e.g. "eye.yaw_deg=10", "eye.center_mm.2=80");
/// the value is JSON (a bare word is taken as a string) and replaces or adds that member before
/// validation, so an override error names the override, not the file.
Scene load_scene_file(const std::string& path, const std::vector<std::string>& overrides = {});

/// Writes a scene document whose file names are relative to `source`'s folder (it was read from the
/// scene file `source`) to `output`, atomically, with those names made relative to `output`'s folder.
/// The document is loaded as a scene first, so one that does not validate is never written
/// (InputError naming the field).
void write_scene_file(nlohmann::json scene, const std::string& source, const std::string& output);

/// Turns the scene's eye to (yaw, pitch) (rad) with its eyelids following the gaze, as loading the
/// scene with those values would (the eyelid mesh is blended again from its glTF file). Loops that
/// pose one scene many times use this instead of reloading it.
void set_gaze(Scene& scene, double yaw, double pitch);

}  // namespace hmd::sim
