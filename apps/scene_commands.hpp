// `hmdsim labels`: exact image labels of a headset scene.
#pragma once

#include <CLI/CLI.hpp>

namespace hmd::app {

void add_scene_commands(CLI::App& app);

}  // namespace hmd::app
