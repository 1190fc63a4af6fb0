#!/usr/bin/env bash
# hmdsim dataset end to end (docs/dataset.md): an unsharded run; three shards as separate processes
# into their own folders, merged; two shards sharing one folder, merged in place; a run killed with
# SIGKILL and resumed; a second process on a running shard refused. Each must equal the unsharded
# run file for file. Then the refusals: gaps,
# overlaps, another SPEC in the folder, finished samples without --resume, bad SPECs and flags.
# Usage: dataset_test.sh HMDSIM SOURCE_DIR
set -u
hmdsim=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
src=$(cd "$2" && pwd)
tmp=$(mktemp -d)
trap 'kill -9 $(jobs -p) 2>/dev/null; rm -rf "$tmp"' EXIT
failures=0
passes=0
check() {  # check NAME STATUS MESSAGE
  if [ "$2" -eq 0 ]; then passes=$((passes + 1)); else failures=$((failures + 1)); echo "FAIL: $1: $3"; fi
}
# expect_error NAME PATTERN ARGS...: exit 2, one stderr line matching, nothing on stdout.
expect_error() {
  local name=$1 pattern=$2; shift 2
  "$hmdsim" "$@" >"$tmp/out" 2>"$tmp/err"; local rc=$?
  check "$name" $(( rc != 2 )) "exit $rc, want 2"
  grep -Eq -- "$pattern" "$tmp/err"; check "$name" $? "stderr does not match /$pattern/: $(cat "$tmp/err")"
  check "$name" $(( $(wc -l <"$tmp/err") != 1 )) "stderr has $(wc -l <"$tmp/err") lines"
  check "$name" $(( $(wc -c <"$tmp/out") != 0 )) "stdout not empty"
}
same() {  # same NAME DIR_A DIR_B: the same files with the same bytes
  diff -r "$2" "$3" >"$tmp/diff" 2>&1; check "$1" $? "$(head -5 "$tmp/diff")"
}

# Eight samples (about a second each at 1 spp) drawing every kind of quantity.
spec=$tmp/spec.json
cat >"$spec" <<EOF
{"format": "hmdsim.dataset/1", "name": "test", "headset": "$src/scenes/stengel2015.json", "samples": 8, "seed": 3,
 "eye": {"pupil_diameter_mm": {"uniform": [2, 7]}, "kappa_horizontal_deg": {"normal": [5, 1], "min": 3, "max": 7}},
 "gaze": {"yaw_deg": {"uniform": [-15, 15]}, "pitch_deg": {"uniform": [-10, 10]}},
 "eyelids": {"openness": {"uniform": [0.5, 1]}, "blink_probability": 0.2},
 "headset_tolerances": {},
 "camera": {"read_noise_e": {"uniform": [2, 4]}}}
EOF

"$hmdsim" dataset "$spec" -o "$tmp/A" --json >"$tmp/a.json" 2>"$tmp/err"
check unsharded $? "exit non-zero: $(cat "$tmp/err")"
check unsharded_count $(( $(wc -l <"$tmp/A/manifest.jsonl") != 8 )) "manifest has $(wc -l <"$tmp/A/manifest.jsonl") lines"
grep -q '"rendered": 8' "$tmp/a.json"; check unsharded_summary $? "$(cat "$tmp/a.json")"
grep -q '"images_per_s"' "$tmp/a.json"; check unsharded_rate $? "no images/s in the summary"
check labels_have_sample $(( $(grep -c '"sample"' "$tmp/A/samples/0000/0000000/labels.json") != 1 )) "labels.json lacks the sample's parameters"

# The same dataset whatever the SPEC's spelling and the working directory.
(cd "$tmp" && "$hmdsim" dataset ./spec.json -o A2 -q >/dev/null 2>"$tmp/err"); check relative_spec $? "$(cat "$tmp/err")"
same spelling_does_not_matter "$tmp/A" "$tmp/A2"

# Three shards as three processes at once, each into its own folder, then merged.
for i in 0 1 2; do "$hmdsim" dataset "$spec" -o "$tmp/B$i" --shard "$i/3" --threads 1 -q >/dev/null 2>"$tmp/err$i" & done
wait
for i in 0 1 2; do check "shard_$i" $(( $(ls "$tmp/B$i/samples/0000" | wc -l) == 0 )) "$(cat "$tmp/err$i")"; done
"$hmdsim" dataset merge "$tmp/B0" "$tmp/B1" "$tmp/B2" -o "$tmp/M" >/dev/null 2>"$tmp/err"
check merge $? "$(cat "$tmp/err")"
same merged_equals_unsharded "$tmp/A" "$tmp/M"

# Two shards sharing one folder, merged in place: its manifest.jsonl is the unsharded one.
"$hmdsim" dataset "$spec" -o "$tmp/S" --shard 0/2 --threads 1 -q >/dev/null & "$hmdsim" dataset "$spec" -o "$tmp/S" --shard 1/2 --threads 1 -q >/dev/null
wait
"$hmdsim" dataset merge "$tmp/S" -o "$tmp/S" >/dev/null 2>"$tmp/err"; check merge_in_place $? "$(cat "$tmp/err")"
rm -f "$tmp/S"/manifest-*.jsonl
same shared_folder_equals_unsharded "$tmp/A" "$tmp/S"

# kill -9 in the middle, then --resume: the same dataset as the uninterrupted run.
"$hmdsim" dataset "$spec" -o "$tmp/K" --threads 1 -q >/dev/null 2>&1 &
pid=$!
for _ in $(seq 1 600); do [ -d "$tmp/K/samples/0000/0000002" ] && break; sleep 0.05; done
kill -9 "$pid" 2>/dev/null; wait "$pid" 2>/dev/null
done_before=$(ls -d "$tmp/K/samples/0000"/000000? 2>/dev/null | wc -l)
check killed_midway $(( done_before < 1 || done_before >= 8 )) "$done_before samples finished before the kill"
check no_manifest_yet $(( $(ls "$tmp/K"/manifest*.jsonl 2>/dev/null | wc -l) != 0 )) "a killed run left a manifest"
expect_error needs_resume 'samples of this shard exist already; give --resume' dataset "$spec" -o "$tmp/K"
"$hmdsim" dataset "$spec" -o "$tmp/K" --resume --json >"$tmp/k.json" 2>"$tmp/err"; check resume $? "$(cat "$tmp/err")"
grep -q "\"kept\": $done_before" "$tmp/k.json"; check resume_kept $? "$(cat "$tmp/k.json")"
check no_partial_left $(( $(ls -a "$tmp/K/samples/0000" | grep -c partial) != 0 )) "a partial folder is left"
same resumed_equals_unsharded "$tmp/A" "$tmp/K"

# Two processes on one shard of one folder: the second is refused while the first runs; once it is
# killed, the kernel has released its lock and --resume takes the shard over.
"$hmdsim" dataset "$spec" -o "$tmp/L" --threads 1 -q >/dev/null 2>&1 &
pid=$!
for _ in $(seq 1 600); do [ -d "$tmp/L/samples/0000/0000001" ] && break; sleep 0.05; done
expect_error shard_locked 'L: another process is rendering shard 0/1 into this folder' dataset "$spec" -o "$tmp/L" --resume
kill -9 "$pid" 2>/dev/null; wait "$pid" 2>/dev/null
"$hmdsim" dataset "$spec" -o "$tmp/L" --resume -q >/dev/null 2>"$tmp/err"; check lock_released_by_a_kill $? "$(cat "$tmp/err")"
same locked_run_equals_unsharded "$tmp/A" "$tmp/L"

# A combination of drawn values the scene refuses fails that sample alone, with its reason.
cat >"$tmp/fail.json" <<EOF
{"format": "hmdsim.dataset/1", "name": "fail", "headset": "$src/scenes/stengel2015.json", "samples": 6,
 "eye": {"pupil_diameter_mm": {"uniform": [9, 11.5]}, "iris_radius_mm": {"uniform": [4.6, 5.8]}}}
EOF
"$hmdsim" dataset "$tmp/fail.json" -o "$tmp/F" >"$tmp/f.txt" 2>"$tmp/err"; check failures_go_on $? "$(cat "$tmp/err")"
grep -Eq 'sample [0-9]+ failed: .*/eye/pupil_diameter_mm: the pupil .* must be smaller than the iris' "$tmp/f.txt"
check failure_reason $? "$(cat "$tmp/f.txt")"
n_failed=$(grep -c '"status":"failed"' "$tmp/F/manifest.jsonl")
check failure_in_manifest $(( n_failed < 1 || n_failed != $(ls "$tmp/F/samples/0000" | grep -c 'failed.json$') )) "$n_failed failed lines"

# Samples live in folders of a thousand: index 1001 is samples/0001/0001001.
sed 's/"samples": 8/"samples": 1002/' "$spec" >"$tmp/big_spec.json"
"$hmdsim" dataset "$tmp/big_spec.json" -o "$tmp/T" --shard 1001/1002 -q >/dev/null 2>"$tmp/err"; check bucket_run $? "$(cat "$tmp/err")"
grep -q '"image":"samples/0001/0001001/image.png"' "$tmp/T/manifest-01001-of-01002.jsonl"
check bucket_layout $? "$(ls -R "$tmp/T/samples" | head -5)"

# Refusals.
expect_error too_many_threads 'dataset: threads' dataset "$spec" -o "$tmp/X" --threads 5000
cp -r "$tmp/M" "$tmp/D"; sed -i '3s/"index":2,/"index":"two",/' "$tmp/D/manifest.jsonl"
expect_error merge_damaged 'D/manifest.jsonl line 3.*/index: expected a sample index from 0 to 7' dataset merge "$tmp/D" -o "$tmp/G"
expect_error merge_into_other 'F: holds another dataset' dataset merge "$tmp/B0" "$tmp/B1" "$tmp/B2" -o "$tmp/F"
# A shard after the headset's files changed is refused: the folder's digest is of the old files.
mkdir -p "$tmp/h"; cp -r "$src/scenes" "$src/assets" "$tmp/h/"
sed "s|$src/scenes/stengel2015.json|$tmp/h/scenes/stengel2015.json|" "$spec" >"$tmp/hspec.json"
"$hmdsim" dataset "$tmp/hspec.json" -o "$tmp/H" --shard 0/4 -q >/dev/null 2>"$tmp/err"; check copied_headset $? "$(cat "$tmp/err")"
sed -i 's/"albedo": 0.04}/"albedo": 0.05}/' "$tmp/h/scenes/stengel2015.json"
expect_error edited_headset 'H: holds another dataset .*another SPEC or headset' dataset "$tmp/hspec.json" -o "$tmp/H" --shard 1/4
expect_error merge_gap 'dataset merge: 2 of 8 samples are missing \(2, 5\)' dataset merge "$tmp/B0" "$tmp/B1" -o "$tmp/G"
expect_error merge_overlap 'sample 0 is in both' dataset merge "$tmp/B0" "$tmp/B0" "$tmp/B1" "$tmp/B2" -o "$tmp/G"
expect_error merge_not_dataset 'no dataset.json' dataset merge "$tmp" -o "$tmp/G"
sed 's/"seed": 3/"seed": 4/' "$spec" >"$tmp/other.json"
expect_error other_spec 'holds another dataset' dataset "$tmp/other.json" -o "$tmp/A" --resume
"$hmdsim" dataset "$tmp/other.json" -o "$tmp/O" --shard 0/3 -q >/dev/null 2>&1
expect_error merge_other_spec 'holds another dataset than' dataset merge "$tmp/B0" "$tmp/O" -o "$tmp/G"
expect_error bad_shard '--shard: "3/3" needs 0 <= i < N' dataset "$spec" -o "$tmp/X" --shard 3/3
expect_error bad_shard_form '--shard: expected i/N' dataset "$spec" -o "$tmp/X" --shard 2
sed 's/"samples": 8/"samples": 8, "sampels": 2/' "$spec" >"$tmp/typo.json"
expect_error spec_unknown_key 'typo.json:1:[0-9]+: /sampels: unknown key' dataset "$tmp/typo.json" -o "$tmp/X"
sed 's/"uniform": \[2, 7\]/"uniform": [2, 14]/' "$spec" >"$tmp/big.json"
expect_error spec_bad_value 'big.json:2:[0-9]+: /eye/pupil_diameter_mm: its highest value 14 is not a valid scene value' dataset "$tmp/big.json" -o "$tmp/X"
expect_error spec_missing 'nothing.json' dataset "$tmp/nothing.json" -o "$tmp/X"
expect_error no_spec 'dataset: give a SPEC file' dataset -o "$tmp/X"
expect_error no_output 'dataset: -o DIR is required' dataset "$spec"
check refused_wrote_nothing $(( $(ls -d "$tmp/X" "$tmp/G" 2>/dev/null | wc -l) != 0 )) "a refused run created its folder"

echo "$passes passed, $failures failed"
[ "$failures" -eq 0 ]
