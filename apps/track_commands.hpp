// `hmdsim track`, `hmdsim lens-mask` and `hmdsim eval pupil | pupil-set`: the pupil trackers and
// their evaluation on rendered frames (docs/tracking.md).
#pragma once

#include <CLI/CLI.hpp>

namespace hmd::app {

void add_track_commands(CLI::App& app);

}  // namespace hmd::app
