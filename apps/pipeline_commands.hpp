// `hmdsim pipeline`: the main job end to end on a simulated built headset (docs/pipeline.md).
#pragma once

#include <CLI/CLI.hpp>

namespace hmd::app {

void add_pipeline_commands(CLI::App& app);

}  // namespace hmd::app
