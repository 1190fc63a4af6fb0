#!/usr/bin/env bash
# Fresh Debian 12, as root: install the dependencies, build, and run the current main job on the
# bundled files (paraxial analysis of the schematic eyes and the DK1-like headset lens, and a traced ray).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/hmdsim optics paraxial scenes/eyes/gullstrand-legrand.json
./build/hmdsim optics paraxial scenes/eyes/navarro1985.json --wavelength-nm 850
./build/hmdsim optics paraxial scenes/lenses/dk1.json --wavelength-nm 850
./build/hmdsim optics trace scenes/lenses/dk1.json --origin-mm 0,8,-15 --dir 0,0,1 --wavelength-nm 850
