#!/usr/bin/env bash
# The model-based gaze from pupils alone against the glints' on a pipeline's built headset
# (docs/gaze.md, "Pupils alone"): eval gaze of the truth's eye after SLIP ("none" for none), the
# calibrated table and model, with TRACKER (hybrid or stengel); prints the model-based lines.
# Usage: scripts/measure-pupils.sh PIPELINE_OUT SIDE SLIP SEED TRACKER
# Writes PIPELINE_OUT/SIDE/pupils-TRACKER-SEED-SLIP/gaze_eval.json (per target: the tracked ellipse and
# the truth, and the eye camera through the hot mirror, for a pinhole eye model such as pye3d).
set -euo pipefail
hmdsim=${HMDSIM:-$(dirname "$0")/../build/hmdsim}
out=$1 side=$2 slip=$3 seed=$4 tracker=$5
d=$out/$side/pupils-$tracker-$seed-${slip//,/_}
slip_flag=()
[ "$slip" = none ] || slip_flag=(--slip "$slip")
"$hmdsim" eval gaze "$out/truth/$side/headset.json" --lut "$out/$side/gaze.lut" --lut-headset "$out/$side/calibrated.json" \
  --model-gaze "${slip_flag[@]}" --method "$tracker" --seed "$seed" -o "$d" -q >"$d.txt"
echo "== $side, slip $slip, seed $seed, $tracker tracker"
grep "model-based" "$d.txt"
