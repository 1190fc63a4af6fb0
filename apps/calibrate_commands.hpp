// `hmdsim calibrate STEP`: recover the headset's parameters from captures (docs/calibration.md).
#pragma once

#include <CLI/CLI.hpp>

namespace hmd::app {

void add_calibrate_commands(CLI::App& app);

}  // namespace hmd::app
