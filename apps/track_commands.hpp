// `hmdsim track`, `hmdsim lens-mask` and `hmdsim eval pupil | pupil-set`: the pupil trackers and
// their evaluation on rendered frames (docs/tracking.md); `hmdsim gaze`, the model-based gaze on
// tracked frames (docs/gaze.md).
#pragma once

#include <CLI/CLI.hpp>

namespace hmd::app {

void add_track_commands(CLI::App& app);

}  // namespace hmd::app
