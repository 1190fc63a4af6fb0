// `hmdsim distortion` and `hmdsim eval distortion`: each eye's display correction from a headset
// scene, and its residual against a headset's exact trace (docs/distortion.md).
#pragma once

#include <CLI/CLI.hpp>

namespace hmd::app {

/// Needs the `eval` group (add_track_commands) to exist.
void add_distortion_commands(CLI::App& app);

}  // namespace hmd::app
