#!/usr/bin/env bash
# End to end (ctest label "slow", about 6 minutes on 2 cores): `hmdsim pipeline` on the right eye of
# the bundled headset, built with seed 5, 8 gaze targets. Checks that every output is there, that the
# report is self-contained and an engineer's record (and renders in chromium), that the truth stays
# aside, and that the calibration recovered the built headset; then a second run killed with SIGKILL
# during calibrate all and continued with --resume gives the same outputs. Usage: pipeline_e2e.sh HMDSIM SOURCE_DIR
set -euo pipefail
hmdsim=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
out=$tmp/pipeline

"$hmdsim" pipeline "$src/scenes/stengel2015.json" -o "$out" --seed 5 --targets 8 >"$tmp/log" 2>&1 || {
  tail -20 "$tmp/log"; echo "FAIL: pipeline exited non-zero"; exit 1; }
grep -q '=== \[6/10\] right eye: eval gaze' "$tmp/log" || { echo "FAIL: no per-stage progress"; exit 1; }

/usr/bin/python3 - "$out" <<'EOF'
import csv, json, os, re, sys
out = sys.argv[1]
fails = []
def need(cond, what):
    if not cond: fails.append(what)

for f in ["report.html", "true_vs_recovered.csv", "pipeline.json", "right/calibrated.json", "right/gaze.lut",
          "right/gaze_nominal.lut", "right/lut.png", "right/gaze_eval/gaze_error.png", "right/report.json",
          "truth/right/headset.json", "truth/right/deviations.json", "right/samples/ahead/labels.png",
          "right/distortion.json", "right/uv_green.exr", "right/distortion_nominal.json",
          "right/distortion_eval/mesh_residual.png", "right/distortion_eval/mesh_cubic_residual.png",
          "right/gaze_eval_slip/gaze_eval.json"]:
    need(os.path.isfile(os.path.join(out, f)), "missing " + f)

html = open(os.path.join(out, "report.html")).read()
# Self-contained: 3 samples + 7 fits inlined, the gaze map, two histograms and the LUT's coverage as
# inline SVG, nothing fetched.
need(html.count("src=\"data:image/png;base64,") >= 10, "report.html inlines fewer than 10 images")
need(html.count("<figure class=\"plot\"><svg") >= 4, "report.html has fewer than 4 plots")
need(re.search(r"(src|href)=\"(?!data:)", html) is None, "report.html refers to an outside file")
# An engineer's record: per step its residual, data used and left out, result; 1-sigma and goal of
# every recovered value; the eye-to-lens distance and the lens profile; gaze in degrees and pixels.
for text in ["reprojection RMS", "views (listed below)", "Views the camera step left out", "<th>1σ</th>",
             "<th>goal</th>", "eye-to-lens distance", "3 lens profile", "eye-side surface error (RMS)",
             "screen error median px", "colour", "angular error (°)", "camera image x (px)", "Display correction",
             "pupil swim", "Robustness: the headset slipped after calibration"]:
    need(text in html, "report.html lacks " + text)
need(html.count("<td class=\"pass\">pass</td>") >= 25, "fewer than 25 passes in the report")
need("<td class=\"fail\">" not in html, "a step or quantity failed its goal")

# The truth stays aside: the calibration never read the built headset.
need("truth" not in open(os.path.join(out, "right/calibrated.json")).read(), "calibrated.json names the truth")

rows = {r["quantity"]: r for r in csv.DictReader(open(os.path.join(out, "true_vs_recovered.csv")))}
def err(name): return abs(float(rows[name]["error"]))
def dev(name): return abs(float(rows[name]["nominal_error"]))
# Bounds: 3-7x what the steps reached on the default built headset (seed 1, `hmdsim pipeline -o out`:
# eye 0.03 mm, lens vertex 0.01 mm, mirror tilt 0.006 deg, camera centre 0.007 mm and 0.017 deg,
# IOR 4e-5), and below the drawn deviations' 1-sigma (0.05-1.2 mm, 0.15-1 deg, 0.001).
bounds = {"eye centre x": 0.2, "eye centre y": 0.2, "eye centre z": 0.2,
          "lens vertex x": 0.05, "lens vertex y": 0.05, "lens vertex z": 0.05,
          "mirror tilt": 0.03, "camera centre x": 0.03, "camera centre y": 0.03, "camera centre z": 0.03,
          "camera view yaw": 0.05, "camera view pitch": 0.05,
          "lens IOR at 830 nm": 2e-4, "lens IOR at 560 nm": 2e-4}
for name, bound in bounds.items():
    need(name in rows, "no row " + name)
    if name in rows: need(err(name) < bound, "%s: recovered - true = %g, bound %g" % (name, err(name), bound))
# The built headset really differs from the design (so the bounds above test a recovery).
need(dev("eye centre z") > 0.05 or dev("eye centre x") > 0.05, "the drawn eye offset is too small to test")

p = json.load(open(os.path.join(out, "pipeline.json")))
g, b = p["eyes"]["right"]["gaze"], p["eyes"]["right"]["gaze_nominal_lut"]
# The calibrated LUT on the built headset: median within 0.3 deg (Stengel et al. report 0.5-1 deg on
# people), and it has to beat the nominal design's LUT on the same frames by a factor of 5.
need(g["median_deg"] < 0.3, "calibrated gaze median %.3f deg" % g["median_deg"])
need(g["median_deg"] * 5 < b["median_deg"], "calibrated %.3f vs nominal %.3f deg" % (g["median_deg"], b["median_deg"]))
need(g["lost"] == 0, "%d frames without a pupil" % g["lost"])
need(p["eyes"]["right"]["gaze_passes"], "gaze does not pass its goals")
need(not p["eyes"]["right"]["calibrated"].startswith("/"), "pipeline.json records a path not relative to itself")
# After the slip (1.4 mm, 1 deg) the table loses degrees, the model-based gaze as a recording keeps
# within the issue's goals (median 0.3, p95 0.8 deg; measured 0.08 / 0.15 deg, docs/gaze.md).
r = p["eyes"]["right"]["robustness"]
need(r["slipped_lut"]["median_deg"] > 2, "the slip cost the table only %.3f deg" % r["slipped_lut"]["median_deg"])
need(r["slipped_model_gaze_sequence"]["median_deg"] < 0.3 and r["slipped_model_gaze_sequence"]["p95_deg"] < 0.8,
     "model-based gaze after the slip %.3f / %.3f deg" % (r["slipped_model_gaze_sequence"]["median_deg"],
                                                         r["slipped_model_gaze_sequence"]["p95_deg"]))
# Pupils alone after the slip (no glints; docs/gaze.md, "Pupils alone"): once the window has refitted
# the centre, the gaze's median is under a fifth of the frames' before it, at the stale calibrated
# centre (measured here, seed 5 with 8 targets: 1.29 deg against 11.7 deg).
ev = json.load(open(os.path.join(out, "right/gaze_eval_slip/gaze_eval.json")))["model_gaze_pupils"]["per_target"]
before = sorted(t["angle_error_deg"] for t in ev if t.get("window_frames") == 0)
after = sorted(t["angle_error_deg"] for t in ev if t.get("window_frames", 0) > 0)
need(before and after and after[len(after) // 2] < 0.2 * before[len(before) // 2],
     "pupils alone after the slip: %s deg after the refit, %s before" % (after, before))
# The drawn user, calibrated with 9 fixations, then slipped: the model-based gaze as a recording
# within the issue's goals; without the user calibration the table loses degrees (docs/gaze.md).
need(abs(r["user_calibration_error"]["kappa_horizontal_deg"]) < 0.3 and r["user_calibration_error"]["eye_center_mm"] < 0.2,
     "user calibration error %s" % r["user_calibration_error"])
need(r["user_model_gaze_sequence"]["median_deg"] < 0.3 and r["user_model_gaze_sequence"]["p95_deg"] < 0.8,
     "drawn user's model-based gaze after the slip %.3f / %.3f deg" % (r["user_model_gaze_sequence"]["median_deg"],
                                                                       r["user_model_gaze_sequence"]["p95_deg"]))
for f in fails: print("FAIL:", f)
print("%d checks failed" % len(fails))
sys.exit(1 if fails else 0)
EOF
# The report in a real browser: it renders, every image loads, no console error.
bash "$(dirname "$0")/report_browser_check.sh" "$out/report.html"

# kill -9 in the middle (issue 20), after capture all and during calibrate all, then --resume: the
# finished stages are kept, the rest run, and the results are the uninterrupted run's byte for byte.
resumed=$tmp/resumed
"$hmdsim" pipeline "$src/scenes/stengel2015.json" -o "$resumed" --seed 5 --targets 8 >"$tmp/killed.log" 2>&1 &
pid=$!
for _ in $(seq 1 3000); do grep -qs '"right/captures"' "$resumed/pipeline-stages.json" && break; sleep 0.1; done
sleep 2
kill -9 "$pid"; wait "$pid" 2>/dev/null || true
test ! -f "$resumed/pipeline.json" || { echo "FAIL: the kill came too late (the run had finished)"; exit 1; }
"$hmdsim" pipeline "$src/scenes/stengel2015.json" -o "$resumed" --seed 9 --targets 8 --resume >"$tmp/other.log" 2>&1 &&
  { echo "FAIL: --resume with another seed was accepted"; exit 1; }
grep -q 'pipeline-stages.json.*/inputs: this output was made with another seed' "$tmp/other.log" ||
  { echo "FAIL: --resume with another seed: $(cat "$tmp/other.log")"; exit 1; }
"$hmdsim" pipeline "$src/scenes/stengel2015.json" -o "$resumed" --seed 5 --targets 8 --resume >"$tmp/resume.log" 2>&1 || {
  tail -20 "$tmp/resume.log"; echo "FAIL: pipeline --resume exited non-zero"; exit 1; }
test "$(grep -c 'finished by the interrupted run, kept (--resume)' "$tmp/resume.log")" -eq 3 ||
  { echo "FAIL: --resume did not keep the 3 finished stages: $(grep '===' "$tmp/resume.log")"; exit 1; }
for f in right/calibrated.json right/gaze.lut right/gaze_nominal.lut right/distortion.json true_vs_recovered.csv truth/right/headset.json; do
  cmp -s "$out/$f" "$resumed/$f" || { echo "FAIL: the resumed run's $f differs from the uninterrupted run's"; exit 1; }
done
echo "pipeline --resume after kill -9: 3 stages kept, the outputs byte-identical"
