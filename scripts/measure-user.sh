#!/usr/bin/env bash
# A drawn user on a pipeline's built headset (docs/gaze.md, "A drawn user, calibrated, then
# slipped"): capture gaze, calibrate gaze through the calibrated headset, the user's headset file
# and LUT, then eval gaze of the drawn user after SLIP with the LUTs and the model-based gaze.
# Usage: scripts/measure-user.sh PIPELINE_OUT SIDE SEED SLIP [calibrate-gaze flags…]
# Writes PIPELINE_OUT/SIDE/user-SEED/ and PIPELINE_OUT/SIDE/calibrated_user-SEED.json.
set -euo pipefail
hmdsim=${HMDSIM:-$(dirname "$0")/../build/hmdsim}
out=$1 side=$2 seed=$3 slip=$4
shift 4
truth=$out/truth/$side/headset.json calibrated=$out/$side/calibrated.json
d=$out/$side/user-$seed user_headset=$out/$side/calibrated_user-$seed.json
rm -rf "$d"
mkdir -p "$d"
"$hmdsim" capture gaze "$truth" --draw-user "$seed" --seed "$seed" -o "$d/capture" -q >/dev/null
"$hmdsim" calibrate gaze "$d/capture" --headset "$calibrated" -o "$d/user.json" "$@" >"$d/calibrate.txt"
# Beside the calibrated file, so that the files it names keep their relative paths.
"$hmdsim" calibrate headset "$calibrated" --user "$d/user.json" -o "$user_headset" >/dev/null
"$hmdsim" lut build "$user_headset" -o "$d/gaze_user.lut" >/dev/null
"$hmdsim" eval gaze "$truth" --draw-user "$seed" --lut "$d/gaze_user.lut" --lut-headset "$user_headset" \
  --baseline-lut "$out/$side/gaze.lut" --baseline-headset "$calibrated" --model-gaze --slip "$slip" --seed "$seed" \
  -o "$d/eval" -q >"$d/eval.txt"
echo "== $side, seed $seed, slip $slip"
grep "vs truth" "$d/calibrate.txt"
grep -E "targets|baseline|model" "$d/eval.txt"
