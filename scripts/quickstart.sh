#!/usr/bin/env bash
# Fresh Debian 12, as root: install the dependencies, build, and run the current main job on the
# bundled files: paraxial data of the schematic eye and the DK1-like lens; eye-camera frames of the
# default headset for three gaze directions, each with its mask and exact labels
# (out/render-yaw*/image.png, radiance.exr, mask.png, labels.json); the lens mask; and the paper's
# pupil tracker on those frames (out/track.jsonl, overlays out/overlay/*.png) scored against their
# labels; the pupil-to-screen LUTs of both eyes (out/gaze.lut, out/gaze_left.lut), the right one
# with its picture and interpolation error
# (out/lut.png); the end-to-end gaze error on rendered targets (out/gaze_eval/); and the headset
# calibration steps built so far on captures rendered from the headset (out/calibration/: camera
# intrinsics, camera pose, mirror pose, lens profile, lens IOR at 830 and 560 nm, lens holder, eye position), merged into a
# calibrated headset file (out/calibration/calibrated.json) and its gaze LUT; docs/calibration.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/hmdsim optics paraxial scenes/eyes/navarro1985.json --wavelength-nm 830
./build/hmdsim optics paraxial scenes/lenses/dk1.json --wavelength-nm 830
mkdir -p out/overlay
for yaw in -20 0 20; do
  mkdir -p out/render-yaw$yaw
  ./build/hmdsim render scenes/stengel2015.json --set eye.yaw_deg=$yaw -o out/render-yaw$yaw
done
./build/hmdsim lens-mask scenes/stengel2015.json -o out/lens_mask.png
./build/hmdsim track out/render-yaw*/image.png --lens-mask out/lens_mask.png -o out/track.jsonl --overlay out/overlay
./build/hmdsim eval pupil --results out/track.jsonl --labels out
./build/hmdsim lut build scenes/stengel2015.json -o out/gaze.lut
./build/hmdsim lut inspect out/gaze.lut -o out/lut.png --headset scenes/stengel2015.json --check 400
./build/hmdsim eval gaze scenes/stengel2015.json --lut out/gaze.lut -o out/gaze_eval
./build/hmdsim lut build scenes/stengel2015-left.json -o out/gaze_left.lut
c=out/calibration
./build/hmdsim capture all scenes/stengel2015.json -o $c/captures
./build/hmdsim calibrate all $c/captures --nominal scenes/stengel2015.json -o $c/calibrated.json
./build/hmdsim lut build $c/calibrated.json -o $c/gaze_calibrated.lut
