#!/usr/bin/env bash
# Fresh Debian 12, as root: install the dependencies, build, and run the current main job on the
# bundled files: paraxial data of the schematic eye and the DK1-like lens, and the exact labels of the
# default headset scene for three gaze directions (written to out/labels-*.json).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/hmdsim optics paraxial scenes/eyes/navarro1985.json --wavelength-nm 830
./build/hmdsim optics paraxial scenes/lenses/dk1.json --wavelength-nm 830
mkdir -p out
for yaw in -20 0 20; do
  ./build/hmdsim labels scenes/stengel2015.json --set eye.yaw_deg=$yaw -o out/labels-yaw$yaw.json
done
