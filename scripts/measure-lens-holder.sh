#!/usr/bin/env bash
# Measures calibration step 5 (docs/calibration.md): the lens holder's pose from its reflective ring,
# chained after steps 1–2 on a headset whose camera and mirror are off their CAD poses, for three lens
# placements (up to 4 mm from the nominal one, tilted) and seeds 1–3. Usage:
# bash scripts/measure-lens-holder.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/lens-holder}
mkdir -p "$out"
h=scenes/stengel2015.json
S=(--set headset.hot_mirror.tilt_deg=19.8 --set 'headset.hot_mirror.center_mm=[40.2,0.1,19.7]'
   --set 'headset.camera.position_mm=[70.6,0.3,45.7]')
# Steps 1–2 once, on the headset's own captures.
./build/hmdsim capture camera $h -o "$out/camera_set" -q "${S[@]}" >/dev/null
./build/hmdsim calibrate camera "$out/camera_set" -o "$out/camera.json" >/dev/null
./build/hmdsim capture camera-pose $h -o "$out/pose_set" "${S[@]}" >/dev/null
./build/hmdsim calibrate camera-pose "$out/pose_set" --camera "$out/camera.json" -o "$out/pose.json" >/dev/null
./build/hmdsim capture mirror $h -o "$out/mirror_set" "${S[@]}" >/dev/null
./build/hmdsim calibrate mirror "$out/mirror_set" --camera "$out/camera.json" --camera-pose "$out/pose.json" \
  -o "$out/mirror.json" >/dev/null
placements=('[33.2,-0.7,53.1] 2.0 -1.5' '[29.0,1.5,51.0] -1.0 1.0' '[35.5,-2.0,54.0] 0.5 0.5')
for p in "${placements[@]}"; do
  read -r vertex yaw pitch <<<"$p"
  for seed in 1 2 3; do
    d=$out/$(echo "$vertex" | tr -d '[]' | tr ',' '_')_seed$seed
    start=$(date +%s.%N)
    ./build/hmdsim capture lens-holder $h -o "$d/set" --seed "$seed" "${S[@]}" \
      --set "headset.lens.eye_side_vertex_mm=$vertex" --set "headset.lens.yaw_deg=$yaw" \
      --set "headset.lens.pitch_deg=$pitch" >/dev/null
    capture_s=$(echo "$(date +%s.%N) - $start" | bc)
    ./build/hmdsim calibrate lens-holder "$d/set" --nominal $h --camera "$out/camera.json" \
      --camera-pose "$out/pose.json" --mirror "$out/mirror.json" -o "$d/lens_holder.json" >/dev/null
    /usr/bin/python3 - "$d/lens_holder.json" "$vertex yaw $yaw pitch $pitch seed $seed" "$capture_s" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); e = r["error_vs_truth"]
print("%s: ring centre %.4f mm (largest 1σ %.4f), tilt %.4f° (1σ yaw %.4f, pitch %.4f), vertex %.4f mm; "
      "RMS %.3f px, %d+%d points; capture %.1f s, fit %.2f s"
      % (sys.argv[2], e["ring_center_mm"], max(r["ring_center_sd_mm"]), e["tilt_deg"], r["yaw_sd_deg"],
         r["pitch_sd_deg"], e["vertex_mm"], r["rms_px"], r["edge_points"]["inner"], r["edge_points"]["outer"],
         float(sys.argv[3]), r["seconds"]))
PY
  done
done
