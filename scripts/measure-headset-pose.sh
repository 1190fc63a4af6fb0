#!/usr/bin/env bash
# Measures calibration steps 1–2 chained (docs/calibration.md): a headset whose camera and mirror are
# off their CAD poses, with a distorted camera; seeds 1–3. Usage: bash scripts/measure-headset-pose.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/headset-pose}
mkdir -p "$out"
S=(--set 'headset.camera={"resolution_px":[640,480],"intrinsics":{"fx":780.0,"fy":781.5,"cx":327.3,"cy":233.8},"distortion":{"k1":-0.18,"k2":0.11,"p1":0.0012,"p2":-0.0008},"position_mm":[70.6,0.3,45.7],"look_at_mm":[40.3,-0.2,20.1]}'
   --set 'headset.hot_mirror.tilt_deg=19.8' --set 'headset.hot_mirror.center_mm=[40.2,0.1,19.7]')
h=scenes/stengel2015.json
for seed in 1 2 3; do
  d=$out/seed$seed
  ./build/hmdsim capture camera $h -o "$d/camera_set" --seed "$seed" -q "${S[@]}" >/dev/null
  ./build/hmdsim calibrate camera "$d/camera_set" -o "$d/camera.json" >/dev/null
  ./build/hmdsim capture camera-pose $h -o "$d/pose_set" --seed "$seed" "${S[@]}" >/dev/null
  ./build/hmdsim calibrate camera-pose "$d/pose_set" --camera "$d/camera.json" -o "$d/pose.json" >/dev/null
  ./build/hmdsim capture mirror $h -o "$d/mirror_set" --seed "$seed" "${S[@]}" >/dev/null
  ./build/hmdsim calibrate mirror "$d/mirror_set" --camera "$d/camera.json" --camera-pose "$d/pose.json" -o "$d/mirror.json" >/dev/null
  /usr/bin/python3 - "$d" "$seed" <<'PY'
import json, sys
d = sys.argv[1]
p = json.load(open(d + "/pose.json")); m = json.load(open(d + "/mirror.json"))
pe, me = p["error_vs_truth"], m["error_vs_truth"]
print("seed %s: camera position %.4f mm (1σ %.4f) rotation %.4f°; mirror centre %.4f mm (1σ %.4f) tilt %+.4f° (1σ %.4f) normal %.4f°"
      % (sys.argv[2], pe["position_mm"], max(p["position_sd_mm"]), pe["rotation_deg"], me["center_mm"],
         max(m["center_sd_mm"]), me["tilt_deg"], m["tilt_sd_deg"], me["normal_deg"]))
PY
done
