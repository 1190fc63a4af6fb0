#!/usr/bin/env bash
# Builds (if needed) and runs the test suite: the GoogleTest cases and the CLI checks, all but the
# slow end-to-end cases (ctest label "slow": `ctest --test-dir build -L slow`, run by .ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
ctest --test-dir build --output-on-failure --parallel "$(nproc)" -LE slow
