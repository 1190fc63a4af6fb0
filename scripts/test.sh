#!/usr/bin/env bash
# Builds (if needed) and runs the whole test suite. Slow end-to-end cases carry the ctest label
# "slow" and run here too (the suite stays within minutes).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
ctest --test-dir build --output-on-failure --parallel "$(nproc)"
