#!/usr/bin/env bash
# Builds (if needed) and runs the whole test suite: the GoogleTest cases and the CLI checks (a few
# seconds after the build).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
ctest --test-dir build --output-on-failure --parallel "$(nproc)"
