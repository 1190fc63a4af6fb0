#!/usr/bin/env bash
# scripts/label-consistency.py (docs/tracking.md, "Real frames") on a six-frame table whose counts
# are known by hand: f2 and f3 copy each other, f3 → f4 and f4 ← f3 change the major axis by 22 %
# and 18 %, f6's only labelled neighbour is beyond a closed frame; the results miss f2 by 9.5 px,
# give f3 no ellipse, f4 2 px off (a hit) and f6 6 px off. Usage: label_consistency_test.sh SOURCE_DIR
set -euo pipefail
tool="$1/scripts/label-consistency.py"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat >"$work/gt.csv" <<'CSV'
image_path,cx,cy,major,minor,angle_deg,state
f1.png,10,10,20,18,0,visible
f2.png,10.5,10,20.5,18,0,visible
f3.png,10.5,10,20.5,18,0,visible
f4.png,11,10,25,18,0,partially_occluded
f5.png,,,,,,closed
f6.png,12,10,25,18,0,partially_occluded
CSV
cat >"$work/r.jsonl" <<'JSON'
{"image": "f1.png", "ellipse": {"center_px": [10.2, 10.1]}}
{"image": "f2.png", "ellipse": {"center_px": [20, 10]}}
{"image": "f3.png", "ellipse": null}
{"image": "f4.png", "ellipse": {"center_px": [11, 12]}}
{"image": "f6.png", "ellipse": {"center_px": [12, 16]}}
JSON
expected="state               frames  copied  size jump >10%  missed (copied, jump)
visible                  3       2               1       2 (2, 1)
partially_occluded       2       0               1       1 (0, 0)"
got=$(/usr/bin/python3 "$tool" "$work/gt.csv" "$work/r.jsonl")
[ "$got" = "$expected" ] || { printf 'expected:\n%s\ngot:\n%s\n' "$expected" "$got"; exit 1; }
# Bad input: one line naming the file, a non-zero exit.
for bad in "$work/none.csv" "$tool"; do
  if msg=$(/usr/bin/python3 "$tool" "$bad" 2>&1); then echo "accepted $bad"; exit 1; fi
  case "$msg" in "$bad"*) ;; *) echo "message does not name $bad: $msg"; exit 1 ;; esac
done
echo "label-consistency: the hand counts, and bad tables refused"
