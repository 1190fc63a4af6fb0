// `hmdsim lut build | query | inspect`: the pupil-to-screen lookup tables (docs/lut-format.md).
#pragma once

#include <CLI/CLI.hpp>


namespace hmd::app {

void add_lut_commands(CLI::App& app);

}  // namespace hmd::app
