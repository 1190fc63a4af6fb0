#!/usr/bin/env bash
# Measures calibration step 6 (docs/calibration.md): the eye's position and eye-to-lens distance on a
# headset whose camera, mirror and lens are off their CAD poses. Steps 1–5 and the glint LUT come
# from `calibrate all` on the headset's own captures; then, for three eye positions and seeds 1–2,
# the registration loop is rendered (capture eye) and located (calibrate eye).
# Usage: bash scripts/measure-eye.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/eye}
mkdir -p "$out"
h=scenes/stengel2015.json
S=(--set headset.hot_mirror.tilt_deg=19.8 --set 'headset.camera.position_mm=[70.6,0.3,45.7]'
   --set 'headset.lens.eye_side_vertex_mm=[33.2,-0.7,53.1]' --set headset.lens.yaw_deg=2.0
   --set headset.lens.pitch_deg=-1.5)
start=$(date +%s.%N)
./build/hmdsim capture all $h -o "$out/captures" "${S[@]}" --set 'eye.center_mm=[33.0,0.8,79.7]' >/dev/null
./build/hmdsim calibrate all "$out/captures" --nominal $h -o "$out/calibration/calibrated.json" >"$out/calibrate_all.log"
echo "capture all + calibrate all: $(echo "$(date +%s.%N) - $start" | bc) s"
grep -A2 '== 6 eye' "$out/calibrate_all.log" | sed -n 3p
for eye in '[33.0,0.8,79.7]' '[30.5,-1.5,77.0]' '[34.0,1.0,81.5]'; do
  for seed in 1 2; do
    d=$out/$(echo "$eye" | tr -d '[]' | tr ',' '_')_seed$seed
    t0=$(date +%s.%N)
    ./build/hmdsim capture eye $h -o "$d" --seed "$seed" -q "${S[@]}" --set "eye.center_mm=$eye" >/dev/null
    t1=$(date +%s.%N)
    ./build/hmdsim calibrate eye "$d" --headset "$out/calibration/optics.json" \
      --glint-lut "$out/calibration/glint_lut.json" -o "$d/eye.json" >/dev/null
    /usr/bin/python3 - "$d/eye.json" "$eye seed $seed" "$(echo "$t1 - $t0" | bc)" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); e = r["error_vs_truth"]
print("eye %s: centre error %.4f mm (x %+.4f, y %+.4f, z %+.4f), eye-to-lens %.3f mm, error %+.4f mm; "
      "%d registration frames (%.1f s), miss %.3f px"
      % (sys.argv[2], e["eye_center_mm"], *e["eye_center_xyz_mm"], r["eye_to_lens_mm"], e["eye_to_lens_mm"],
         r["registration_steps"], float(sys.argv[3]), r["registered_miss_px"]))
PY
  done
done
