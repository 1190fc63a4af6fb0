// `hmdsim optics ...`: material indices, paraxial analysis and ray traces of system files.
#pragma once

#include <CLI/CLI.hpp>

namespace hmd::app {

/// Adds the `optics` subcommand tree to `app`. Each leaf runs when parsed.
void add_optics_commands(CLI::App& app);

}  // namespace hmd::app
