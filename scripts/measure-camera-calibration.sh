#!/usr/bin/env bash
# Measures calibration step 1 (docs/calibration.md): five seeds, both targets, on a camera unlike the
# default headset's. Usage: bash scripts/measure-camera-calibration.sh [OUT_DIR]   (after a build)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/camera-calibration}
mkdir -p "$out"
CAM='headset.camera={"resolution_px":[640,480],"intrinsics":{"fx":780.0,"fy":781.5,"cx":327.3,"cy":233.8},"distortion":{"k1":-0.18,"k2":0.11,"p1":0.0012,"p2":-0.0008},"position_mm":[70.225,0.0,46.2],"look_at_mm":[40.0,0.0,20.0]}'
for seed in 1 2 3 4 5; do
  for pattern in circles checkerboard; do
    target=()
    [ "$pattern" = checkerboard ] && target=(--pattern checkerboard --grid 13x8 --pitch-mm 3)
    start=$(date +%s%N)
    ./build/hmdsim capture camera scenes/stengel2015.json -o "$out/$pattern$seed" --seed "$seed" -q "${target[@]}" \
      --set "$CAM" >/dev/null
    capture_s=$(( ($(date +%s%N) - start) / 1000000 ))
    ./build/hmdsim calibrate camera "$out/$pattern$seed" --json >"$out/$pattern$seed.json"
    /usr/bin/python3 - "$out/$pattern$seed.json" "$pattern" "$seed" "$capture_s" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); e = d["error_vs_truth"]; s = d["stddev"]
print("%s seed %s: views %d/%d rms %.4f fx %+.4f%% fy %+.4f%% cx %+.3f cy %+.3f px (sd cx %.3f cy %.3f) calib %.2fs capture %.1fs"
      % (sys.argv[2], sys.argv[3], len(d["views"]), len(d["views"]) + len(d["rejected"]), d["rms_px"], e["fx_percent"],
         e["fy_percent"], e["cx_px"], e["cy_px"], s["cx"], s["cy"], d["seconds"], float(sys.argv[4]) / 1000))
PY
  done
done
