#!/usr/bin/env bash
# Runs the calibration commands with two hmdsim builds and compares what they print and write
# (the check that a refactoring under the CLI changed no output; docs/calibration.md):
#   compare-cli.sh OLD_HMDSIM NEW_HMDSIM WORKDIR [HEADSET]
# capture all, calibrate all, and every calibrate step alone, each build into WORKDIR/{old,new}.
#   compare-cli.sh --compare OLD_DIR NEW_DIR
# compares two output folders made alike (two `hmdsim pipeline -o` folders, with their stdout saved
# as pipeline.out in each).
# Standard output is compared with the working folder and wall-clock times ("0.13 s") masked; every
# JSON file with its "seconds" fields left out; every PNG (captures and overlays) byte for byte.
# Exit 0 when all agree.
set -uo pipefail
compare() {  # compare OLD_DIR NEW_DIR
/usr/bin/python3 - "$1" "$2" <<'PY'
import glob, hashlib, json, os, re, sys
old_root, new_root = (os.path.abspath(d) for d in sys.argv[1:3])
bad = 0
def masked(path, root):
    text = open(path).read().replace(root, "DIR")
    return re.sub(r"\b[0-9]+(\.[0-9]+)? s\b|at [0-9]+:[0-9]{2}\)", "T", text)
def norm(x, root):
    if isinstance(x, dict): return {k: norm(v, root) for k, v in x.items() if k != "seconds"}
    if isinstance(x, list): return [norm(v, root) for v in x]
    if isinstance(x, str): return x.replace(root, "DIR")
    return x
def files(pattern):
    return sorted(glob.glob(os.path.join(old_root, "**", pattern), recursive=True))
def twin(f):
    return os.path.join(new_root, os.path.relpath(f, old_root))
outs, jsons, pngs = files("*.out"), files("*.json"), files("*.png")
for f in outs:
    if not os.path.exists(twin(f)) or masked(f, old_root) != masked(twin(f), new_root):
        print("stdout differs:", os.path.relpath(f, old_root)); bad += 1
for f in jsons:
    g = twin(f)
    if not os.path.exists(g) or norm(json.load(open(f)), old_root) != norm(json.load(open(g)), new_root):
        print("JSON differs:", os.path.relpath(f, old_root)); bad += 1
digest = lambda p: hashlib.sha256(open(p, "rb").read()).hexdigest()
for f in pngs:
    if not os.path.exists(twin(f)) or digest(f) != digest(twin(f)):
        print("PNG differs:", os.path.relpath(f, old_root)); bad += 1
print(f"compared {len(outs)} outputs, {len(jsons)} JSON files, {len(pngs)} PNGs: {bad} differ")
sys.exit(1 if bad else 0)
PY
}
if [ "${1:-}" = --compare ]; then compare "${2:?OLD_DIR}" "${3:?NEW_DIR}"; exit; fi
old=${1:?usage: compare-cli.sh OLD NEW WORKDIR [HEADSET]}; new=${2:?}; work=${3:?}
here=$(cd "$(dirname "$0")/.." && pwd)
s=${4:-$here/scenes/stengel2015.json}
run() {  # run HMDSIM DIR
  local h=$1 o=$2
  mkdir -p "$o/s"
  "$h" capture all "$s" -o "$o/cap" > "$o/capture_all.out" 2>/dev/null
  "$h" calibrate all "$o/cap" --nominal "$s" -o "$o/cal/calibrated.json" > "$o/calibrate_all.out" 2>/dev/null
  "$h" calibrate camera "$o/cap/camera" -o "$o/s/camera.json" > "$o/camera.out" 2>&1
  "$h" calibrate camera-pose "$o/cap/camera-pose" --camera "$o/s/camera.json" -o "$o/s/pose.json" > "$o/pose.out" 2>&1
  "$h" calibrate mirror "$o/cap/mirror" --camera "$o/s/camera.json" --camera-pose "$o/s/pose.json" \
    -o "$o/s/mirror.json" --json > "$o/mirror.out" 2>&1
  "$h" calibrate lens-profile "$o/cap/lens-scan.ply" -o "$o/s/lens.json" --report "$o/s/lens_report.json" \
    --truth "$s" > "$o/profile.out" 2>&1
  "$h" calibrate ior "$o/cap/ior-830" --camera "$o/s/camera.json" --lens "$o/s/lens.json" -o "$o/s/ior.json" \
    --overlay "$o/s/ior_overlay" > "$o/ior.out" 2>&1
  "$h" calibrate lens-holder "$o/cap/lens-holder" --nominal "$s" --camera "$o/s/camera.json" \
    --camera-pose "$o/s/pose.json" --mirror "$o/s/mirror.json" -o "$o/s/holder.json" > "$o/holder.out" 2>&1
  "$h" calibrate eye "$o/cap/eye" --headset "$o/cal/optics.json" --glint-lut "$o/cal/glint_lut.json" \
    -o "$o/s/eye.json" --overlay "$o/s/eye_overlay" > "$o/eye.out" 2>&1
  "$h" calibrate headset "$s" -o "$o/s/headset.json" --camera "$o/s/camera.json" --camera-pose "$o/s/pose.json" \
    --mirror "$o/s/mirror.json" --lens-profile "$o/s/lens_report.json" --ior "$o/s/ior.json" \
    --lens-holder "$o/s/holder.json" --eye "$o/s/eye.json" > "$o/headset.out" 2>&1
}
run "$old" "$work/old"
run "$new" "$work/new"
compare "$work/old" "$work/new"
