// `hmdsim capture STEP`: render a calibration capture set from a headset scene (docs/calibration.md).
#pragma once

#include <CLI/CLI.hpp>

namespace hmd::app {

void add_capture_commands(CLI::App& app);

}  // namespace hmd::app
