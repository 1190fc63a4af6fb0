#!/usr/bin/env bash
# The sim-to-real benchmark's interface (bench/sim2real/sim2real.py, docs/rendering.md): a tiny
# rendered set, a few seconds of training, its gt.csv and the evaluation, the windows' geometry, and
# its one-line errors.
#   sim2real_test.sh HMDSIM SOURCE_DIR        (label "slow": about 40 s)
set -uo pipefail
hmdsim=${1:?usage: sim2real_test.sh HMDSIM SOURCE_DIR}
src=$(cd "${2:?usage: sim2real_test.sh HMDSIM SOURCE_DIR}" && pwd)
tool="$src/bench/sim2real/sim2real.py"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
check() { if [ "$2" -ne 0 ]; then echo "FAIL $1: $3"; failures=$((failures + 1)); else echo "ok $1"; fi; }
/usr/bin/python3 - "$src/scenes/datasets/stengel2015-tracking.json" "$src/scenes/stengel2015.json" "$tmp/spec.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
s.update(samples=6, headset=sys.argv[2], name="sim2real test")
json.dump(s, open(sys.argv[3], "w"))
PY
/usr/bin/python3 "$tool" train --spec "$tmp/spec.json" --minutes 0.05 --out "$tmp/model.pt" --hmdsim "$hmdsim" >"$tmp/train.out" 2>"$tmp/train.err"
check train $? "$(tail -3 "$tmp/train.err")"
grep -q '"samples": 6' "$tmp/train.out"; check train_report $? "$(cat "$tmp/train.out")"
# A budget in steps does exactly that many, on the same set.
/usr/bin/python3 "$tool" train --spec "$tmp/spec.json" --steps 3 --data "$tmp/model-data" --out "$tmp/steps.pt" >"$tmp/steps.out" 2>&1
check train_steps $? "$(tail -3 "$tmp/steps.out")"
grep -q '"steps": 3,' "$tmp/steps.out"; check train_steps_report $? "$(tail -1 "$tmp/steps.out")"
/usr/bin/python3 "$tool" gt --dataset "$tmp/model-data" -o "$tmp/gt.csv" >/dev/null
check gt $? "gt --dataset failed"
ok_samples=$(grep -c '"status": *"ok"' "$tmp/model-data/manifest.jsonl")
[ "$(head -1 "$tmp/gt.csv")" = "image_path,cx,cy,major,minor,angle_deg,state" ] && [ "$ok_samples" -ge 4 ] &&
  [ "$(wc -l <"$tmp/gt.csv")" -eq $((ok_samples + 1)) ]
check gt_rows $? "$(head -3 "$tmp/gt.csv")"
/usr/bin/python3 "$tool" eval --model "$tmp/model.pt" --gt "$tmp/gt.csv" --json >"$tmp/eval.json" 2>"$tmp/eval.err"
check eval $? "$(cat "$tmp/eval.err")"
/usr/bin/python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["frames"] >= 4 and 0 <= d["det_5px"] <= 1 and "mean_error_px" in d and "offset_within_5px" in d, d' "$tmp/eval.json"
check eval_json $? "$(head -c 300 "$tmp/eval.json")"
# The windows' geometry: a bright spot (Gaussian, sd 6 px) at a known place lands where to_window
# says (its centroid to a tenth of a network pixel), and from_window inverts to_window.
/usr/bin/python3 - "$tool" <<'PY'
import importlib.util, sys, torch
spec = importlib.util.spec_from_file_location("sim2real", sys.argv[1])
m = importlib.util.module_from_spec(spec)
spec.loader.exec_module(m)
ys, xs = torch.meshgrid(torch.arange(480, dtype=torch.float32), torch.arange(640, dtype=torch.float32), indexing="ij")
img = torch.exp(-((xs - 300.3) ** 2 + (ys - 200.7) ** 2) / (2 * 6.0 ** 2))[None, None]
c = torch.tensor([[300.3, 200.7]])
for x0, y0, width in [(250.0, 160.0, 192.0), (100.0, 90.0, 480.0)]:
    x0, y0, width = torch.tensor([x0]), torch.tensor([y0]), torch.tensor([width])
    height = width * m.IN_H / m.IN_W
    out = m.crop(img, x0, y0, width, height)[0, 0]
    ys, xs = torch.meshgrid(torch.arange(m.IN_H, dtype=torch.float32), torch.arange(m.IN_W, dtype=torch.float32), indexing="ij")
    got = torch.tensor([(out * xs).sum() / out.sum(), (out * ys).sum() / out.sum()])
    want = m.to_window(c, x0, y0, width, height)[0]
    assert (got - want).abs().max() < 0.1, (got, want)
    assert (m.from_window(want[None], x0, y0, width, height) - c).abs().max() < 1e-4
PY
check window_geometry $? "a crop does not put a pixel where to_window says"
# The heat-map loss: a map that is the log of its one-cell Gaussian target, centred on the truth,
# costs only the soft-argmax's smooth L1 (the Jensen-Shannon part within 1e-6); the map of a point
# far from the truth pays nearly log 2 (the divergence of two disjoint distributions).
/usr/bin/python3 - "$tool" <<'PY'
import importlib.util, math, sys, torch
spec = importlib.util.spec_from_file_location("sim2real", sys.argv[1])
m = importlib.util.module_from_spec(spec)
spec.loader.exec_module(m)
h, w = m.IN_H // 2, m.IN_W // 2
xs = (torch.arange(w) + 0.5) * (m.IN_W / w) - 0.5
ys = (torch.arange(h) + 0.5) * (m.IN_H / h) - 0.5
truth = torch.tensor([[40.3, 30.8]])
sigma = m.IN_W / w
target = -0.5 * (((xs[None, :] - truth[0, 0]) / sigma) ** 2 + ((ys[:, None] - truth[0, 1]) / sigma) ** 2)
l1 = torch.nn.functional.smooth_l1_loss(m.soft_argmax(target[None]), truth)
assert abs(m.heat_loss(target[None], truth) - l1) < 1e-6, (m.heat_loss(target[None], truth), l1)
far = torch.full((1, h, w), -50.0)
far[0, 2, 2] = 50.0
js = m.heat_loss(far, truth) - torch.nn.functional.smooth_l1_loss(m.soft_argmax(far), truth)
assert abs(js - math.log(2)) < 1e-3, js
PY
check heat_loss $? "the heat map's Jensen-Shannon term is not 0 on its own target or log 2 on a disjoint one"
# Errors: one line naming the file and what is wrong, exit 2.
expect_error() {
  local name=$1 want=$2; shift 2
  /usr/bin/python3 "$tool" "$@" >/dev/null 2>"$tmp/err"
  local rc=$?
  [ $rc -eq 2 ] && grep -q -- "$want" "$tmp/err" && [ "$(wc -l <"$tmp/err")" -eq 1 ]
  check "$name" $? "exit $rc, stderr: $(head -c 300 "$tmp/err")"
}
printf 'image_path,x\nframe.png,1\n' >"$tmp/bad.csv"
expect_error eval_bad_columns 'bad.csv: line 1: expected the columns' eval --model "$tmp/model.pt" --gt "$tmp/bad.csv"
printf 'image_path,cx,cy,major,minor,angle_deg\nmissing.png,1,2,3,3,0\n' >"$tmp/missing.csv"
expect_error eval_missing_image 'missing.png: cannot read the image' eval --model "$tmp/model.pt" --gt "$tmp/missing.csv"
expect_error eval_not_a_model 'gt.csv: cannot read the model' eval --model "$tmp/gt.csv" --gt "$tmp/gt.csv"
expect_error eval_bad_passes '--passes: expected positive whole numbers' eval --model "$tmp/model.pt" --gt "$tmp/gt.csv" --passes 0
expect_error train_bad_steps '--steps: expected a positive whole number' train --spec "$tmp/spec.json" --steps 0 --out "$tmp/m.pt"
expect_error train_no_budget 'one of the arguments --minutes --steps is required' train --spec "$tmp/spec.json" --out "$tmp/m.pt"
expect_error train_bad_minutes '--minutes: expected a positive number' train --spec "$tmp/spec.json" --minutes -1 --out "$tmp/m.pt"
[ "$failures" -eq 0 ] || { echo "$failures sim2real checks failed"; exit 1; }
echo "sim2real: all checks pass"
