// `hmdsim render`: one eye-camera frame with its labels.
#pragma once

#include <CLI/CLI.hpp>

namespace hmd::app {

void add_render_commands(CLI::App& app);

}  // namespace hmd::app
