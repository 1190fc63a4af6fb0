// `hmdsim dataset SPEC -o DIR [--shard i/N] [--resume]` and `hmdsim dataset merge` (docs/dataset.md).
#pragma once

#include <CLI/CLI.hpp>

namespace hmd::app {

void add_dataset_commands(CLI::App& app);

}  // namespace hmd::app
