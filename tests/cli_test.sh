#!/usr/bin/env bash
# The CLI as a user drives it: --json documents on stdout, and for bad input one error line on stderr,
# exit code 2 (1 or more for flag errors), nothing on stdout. Usage: cli_test.sh HMDSIM SOURCE_DIR
set -u
hmdsim=$1
src=$2
failures=0
passes=0
tmp=$(mktemp -d)
trap 'umount "$tmp/small" 2>/dev/null; rm -rf "$tmp"' EXIT

check() {  # check NAME CONDITION-EXIT-STATUS MESSAGE
  if [ "$2" -eq 0 ]; then passes=$((passes + 1)); else failures=$((failures + 1)); echo "FAIL: $1: $3"; fi
}

# expect_ok NAME JQ-LIKE-REGEX ARGS...: exit 0, stdout a JSON document matching REGEX.
expect_ok() {
  local name=$1 pattern=$2; shift 2
  "$hmdsim" "$@" >"$tmp/out" 2>"$tmp/err"; local rc=$?
  check "$name" $(( rc != 0 )) "exit $rc, stderr: $(cat "$tmp/err")"
  /usr/bin/python3 -c 'import json,sys; json.load(open(sys.argv[1]))' "$tmp/out" 2>/dev/null
  check "$name" $? "stdout is not one JSON document"
  grep -Eq -- "$pattern" "$tmp/out"
  check "$name" $? "stdout does not match /$pattern/: $(head -c 400 "$tmp/out")"
}

# expect_error NAME EXIT MESSAGE-REGEX ARGS...: exit EXIT, one stderr line matching, empty stdout.
expect_error() {
  local name=$1 want_rc=$2 pattern=$3; shift 3
  "$hmdsim" "$@" >"$tmp/out" 2>"$tmp/err"; local rc=$?
  check "$name" $(( rc != want_rc )) "exit $rc, want $want_rc"
  grep -Eq -- "$pattern" "$tmp/err"
  check "$name" $? "stderr does not match /$pattern/: $(cat "$tmp/err")"
  check "$name" $(( $(wc -l <"$tmp/err") != 1 )) "stderr has $(wc -l <"$tmp/err") lines, want 1"
  check "$name" $(( $(wc -c <"$tmp/out") != 0 )) "stdout not empty"
}

gle=$src/scenes/eyes/gullstrand-legrand.json
dk1=$src/scenes/lenses/dk1.json

expect_ok ior_json '"n": 1\.4837[89]' optics ior pmma --wavelength-nm 830 --json
expect_ok paraxial_json '"power_D": 59\.9[3-5]' optics paraxial "$gle" --json
expect_ok paraxial_pupil '"entrance_pupil_mm": 3\.0[34]' optics paraxial "$gle" --json
expect_ok paraxial_ir '"wavelength_nm": 850' optics paraxial "$dk1" --wavelength-nm 850 --json
expect_ok trace_json '"status": "ok"' optics trace "$dk1" --origin-mm 0,5,-12 --dir 0,0,1 --json
expect_ok trace_vignetted '"status": "outside the aperture"' optics trace "$dk1" --origin-mm 0,25,-12 --json
expect_ok trace_eye '"stopped_at": null' optics trace "$gle" --origin-mm 0,1,-20 --json
expect_ok trace_on_axis '"stopped_at": null' optics trace "$gle" --origin-mm 0,0,-20 --json
expect_ok trace_far '"stopped_at": null' optics trace "$dk1" --origin-mm 5,3,-10000 --json
expect_ok trace_huge_dir '"stopped_at": null' optics trace "$dk1" --origin-mm 0,0,-10 --dir 0,1e-300,1e300 --json

expect_ok solve_pupil '"converged": true' optics solve "$gle" --from-mm 8,-6,-30 --to-mm 2,0,3.6 --json
expect_ok solve_glint '"interaction": "reflect"' optics solve "$gle" --from-mm 0,-5,-40 --to-mm 15,0,-20 --reflect-at 0 --json
expect_ok solve_unreachable '"converged": false' optics solve "$gle" --from-mm 0,0,-30 --to-mm 9,0,3.6 --json
expect_error solve_bad_surface 2 '--reflect-at: surface 9 does not exist' optics solve "$gle" --from-mm 0,0,-30 --to-mm 0,0,-5 --reflect-at 9
expect_error solve_negative_surfaces 2 '--surfaces' optics solve "$gle" --from-mm 0,0,-30 --to-mm 0,0,-5 --surfaces -1

scene=$src/scenes/stengel2015.json
expect_ok labels_json '"format": "hmdsim.labels/1"' labels "$scene" --json
expect_ok labels_gaze '"yaw_deg": 20' labels "$scene" --set eye.yaw_deg=20 --json
"$hmdsim" labels "$scene" -o "$tmp/labels.json" >/dev/null 2>&1
check labels_file $? "labels -o failed"
/usr/bin/python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert len(d["glints"]) == 25 and d["pupil"]["ellipse"]' "$tmp/labels.json"
check labels_file_content $? "labels file lacks glints or the pupil ellipse"
expect_error labels_bad_set 2 '^hmdsim: error: --set eye.yaw_deg=x: /eye/yaw_deg: expected a number' labels "$scene" --set eye.yaw_deg=x -o "$tmp/none.json"
[ ! -e "$tmp/none.json" ]
check labels_no_output_on_error $? "an output file was written despite the error"
"$hmdsim" labels "$scene" -o "$tmp/made/dir/l.json" >/dev/null 2>&1 && [ -f "$tmp/made/dir/l.json" ]
check labels_makes_dirs $? "labels -o did not create the missing directories"
: >"$tmp/a_file"
expect_error labels_dir_is_file 2 'a_file exists and is not a directory' labels "$scene" -o "$tmp/a_file/l.json"
# render: a frame with its mask and labels; errors before any work, and nothing written.
mkdir -p "$tmp/frame"
"$hmdsim" render "$scene" -o "$tmp/frame" --spp 1 --set eye.yaw_deg=10 --window 200,120,240,240 -q >/dev/null 2>"$tmp/err"
check render_runs $? "render failed: $(cat "$tmp/err")"
for f in image.png radiance.exr mask.png labels.json; do
  test -s "$tmp/frame/$f"; check "render_writes_$f" $? "$f missing"
done
/usr/bin/python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["render"]["spp"] == 1 and d["mask_classes"]["1"] == "pupil" and d["gaze"]["yaw_deg"] == 10 and d["pupil"]["ellipse"]' "$tmp/frame/labels.json"
check render_labels_content $? "labels.json lacks render, mask classes, gaze or the pupil ellipse"
# The previews beside a render; the window changes no label and is recorded; -o is created.
for f in mask_preview.png labels.png; do
  test -s "$tmp/frame/$f"; check "render_writes_$f" $? "$f missing"
done
"$hmdsim" render "$scene" -o "$tmp/frame_full/new" --spp 1 --set eye.yaw_deg=10 --no-exr --no-preview -q >/dev/null 2>"$tmp/err"
check render_makes_output_dir $? "render into a new directory failed: $(cat "$tmp/err")"
test ! -e "$tmp/frame_full/new/labels.png"; check render_no_preview $? "--no-preview wrote labels.png"
/usr/bin/python3 - "$tmp/frame/labels.json" "$tmp/frame_full/new/labels.json" <<'EOF2'
import json, sys
w, f = (json.load(open(p)) for p in sys.argv[1:3])
assert w["render"]["window"] == [200, 120, 240, 240] and f["render"]["window"] is None, "window not recorded"
assert w["pupil"]["visibility"] == f["pupil"]["visibility"], (w["pupil"]["visibility"], f["pupil"]["visibility"])
assert w["pupil"]["visibility"]["state"] == "visible"
assert w["glints"] == f["glints"] and w["pupil"]["ellipse"] == f["pupil"]["ellipse"]
assert not w["scene_file"].startswith("/") and w["scene_file"].endswith("stengel2015.json"), w["scene_file"]
EOF2
check render_window_changes_no_label $? "a window changed the labels"
# One CLI contract: typos named with the nearest name, the subcommand's help, one line, exit 2.
expect_error unknown_subcommand 2 '^hmdsim: error: unknown subcommand rendr \(did you mean render\?\); see hmdsim --help$' rendr "$scene"
expect_error unknown_nested 2 '^hmdsim: error: calibrate: unknown subcommand camra \(did you mean camera\?\); see hmdsim calibrate --help$' calibrate camra
expect_error missing_subcommand 2 'calibrate: a subcommand is required: one of camera, ' calibrate
expect_error dataset_typo 2 '^hmdsim: error: dataset: mrege is neither a SPEC file nor a subcommand \(did you mean merge\?\)' dataset mrege -o "$tmp/merged"
expect_error unknown_flag 2 '^hmdsim: error: render: unknown flag --spo \(did you mean --spp\?\); see hmdsim render --help$' render "$scene" --spo 4
expect_error not_an_integer 2 '^hmdsim: error: --spp: expected an integer, got abc; see hmdsim render --help$' render "$scene" --spp abc
expect_error integer_out_of_range 2 '^hmdsim: error: --spp: 99999999999 is out of range for an integer' render "$scene" --spp 99999999999
expect_error negative_count 2 '^hmdsim: error: --seed: -1 is out of range: it must be 0 or more; see hmdsim render --help$' render "$scene" --seed -1
expect_error spectacles_too_close 2 '^hmdsim: error: --set eye\.spectacles=\{"sphere_d": -3\}: /eye/spectacles/vertex_distance_mm: the spectacles reach z = 50\.[0-9]+ mm, within 1 mm of the headset lens.s eye-side vertex \(z = 52 mm\): move the eye back' render "$scene" -o "$tmp/glasses_out" --set 'eye.spectacles={"sphere_d": -3}'
test ! -e "$tmp/glasses_out"; check spectacles_too_close_no_output $? "an output folder was made"
expect_error caruncle_bad_width 2 '^hmdsim: error: --set eye\.caruncle=\{"width_mm": 9\}: /eye/caruncle/width_mm: width_mm must lie within \[1, 5\] mm' render "$scene" -o "$tmp/caruncle_out" --set 'eye.caruncle={"width_mm": 9}'
test ! -e "$tmp/caruncle_out"; check caruncle_bad_width_no_output $? "an output folder was made"
expect_error spectacles_bad_axis 2 '/eye/spectacles/axis_deg: axis_deg must lie within \[0, 180\]' render "$scene" -o "$tmp/glasses_out" --set 'eye.center_mm=[32,0,88.5]' --set 'eye.spectacles={"axis_deg": 181}'
expect_error count_out_of_range 2 '^hmdsim: error: --seed: 18446744073709551616 is out of range \(more than 2\^64 - 1\)' render "$scene" --seed 18446744073709551616
expect_error number_out_of_range 2 '^hmdsim: error: --wavelength-nm: 1e999 is out of range \(too large for a double\); see hmdsim optics ior --help$' optics ior pmma --wavelength-nm 1e999
expect_error set_out_of_range 2 '^hmdsim: error: --set eye.yaw_deg=1e400: /eye/yaw_deg: number 1e400 is out of range' labels "$scene" --set eye.yaw_deg=1e400
"$hmdsim" help render >"$tmp/out" 2>&1; check help_subcommand $? "hmdsim help render failed"
grep -q '^Usage: hmdsim render \[OPTIONS\] SCENE' "$tmp/out"; check help_names_the_command $? "help: $(head -3 "$tmp/out")"
expect_error help_unknown 2 '^hmdsim: error: unknown subcommand nonsense; see hmdsim --help$' help nonsense
# Safe outputs: a pipe or device is written to, never replaced; a full disk is an error; "-" is
# stdout; a long name's temporary stays a legal name. Only regular files are read; an image header
# claiming more than hmdsim reads is refused before any allocation.
mkfifo "$tmp/out.fifo"
cat "$tmp/out.fifo" >"$tmp/fifo_copy" &
"$hmdsim" labels "$scene" -o "$tmp/out.fifo" >/dev/null 2>"$tmp/err"; check output_to_pipe $? "labels -o FIFO: $(cat "$tmp/err")"
wait
test -p "$tmp/out.fifo"; check pipe_stays_a_pipe $? "the FIFO was replaced by a file"
/usr/bin/python3 -c 'import json,sys; json.load(open(sys.argv[1]))' "$tmp/fifo_copy"; check pipe_got_the_document $? "the FIFO's reader got no JSON"
if [ -c /dev/full ]; then
  expect_error output_disk_full 2 '^hmdsim: error: /dev/full: write failed: the disk is full$' labels "$scene" -o /dev/full
  expect_error image_disk_full 2 '^hmdsim: error: /dev/full: write failed: the disk is full$' lens-mask "$scene" -o /dev/full
  test -c /dev/full; check device_stays_a_device $? "/dev/full is no longer a character device"
fi
# A file system that fills up during a render (a 64 KiB tmpfs, where this machine lets root mount
# one): an error naming the file, and no short file or temporary under any name.
mkdir -p "$tmp/small"
if mount -t tmpfs -o size=64k tmpfs "$tmp/small" 2>/dev/null; then
  expect_error render_disk_full 2 'radiance.exr: write failed: the disk is full' render "$scene" -o "$tmp/small/frame" --spp 1 -q
  check disk_full_leaves_no_short_file $(( $(ls -A "$tmp/small/frame" | grep -cv '^image.png$') != 0 )) "left behind: $(ls -A "$tmp/small/frame")"
  /usr/bin/python3 -c 'import sys; d=open(sys.argv[1],"rb").read(); assert d.endswith(b"IEND\xaeB`\x82")' "$tmp/small/frame/image.png"
  check disk_full_image_complete $? "image.png is cut short"
  umount "$tmp/small"
else
  echo "note: no tmpfs mount here; the full-disk case ran on /dev/full only"
fi
"$hmdsim" labels "$scene" -o - >"$tmp/out" 2>"$tmp/err"
/usr/bin/python3 -c 'import json,sys; json.load(open(sys.argv[1]))' "$tmp/out"; check output_dash_is_stdout $? "-o - did not print just the document"
long=$(printf 'a%.0s' $(seq 1 245)).json
"$hmdsim" labels "$scene" -o "$tmp/$long" >/dev/null 2>"$tmp/err" && test -s "$tmp/$long"; check long_output_name $? "a 250-character name: $(cat "$tmp/err")"
expect_error image_without_extension 2 'noext: give the image a name ending in .png or .exr' lens-mask "$scene" -o "$tmp/noext"
# Clean text: a file's string that would steer the terminal is refused by its field, escaped.
expect_error control_characters 2 '/name: contains a control character \("\\u001b\[31mred"\)' labels "$scene" --set 'name="\u001b[31mred"'
grep -q "$(printf '\033')" "$tmp/err"; check control_characters_escaped $(( $? == 0 )) "the message carries the raw escape"
mkfifo "$tmp/in.fifo"
expect_error input_pipe_refused 2 'in.fifo: cannot read: not a regular file' track "$tmp/in.fifo"
expect_error input_directory_refused 2 'cannot read: a directory, not a file' lut query "$tmp" --pupil-px 1,2
/usr/bin/python3 - "$tmp/bomb.png" <<'EOF2'
import struct, sys, zlib
def chunk(kind, data): return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xffffffff)
open(sys.argv[1], "wb").write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 20000, 20000, 8, 0, 0, 0, 0)) +
                              chunk(b"IDAT", zlib.compress(b"")) + chunk(b"IEND", b""))
EOF2
expect_error image_header_too_large 2 'bomb.png: the image claims 20000x20000 px, more than the 16 Mi px \(4096 x 4096\) hmdsim reads' track "$tmp/bomb.png"
# A valid 65 KB PNG of 8192 x 8192 zeros: tracking it took 1.7 GB (ASan build) before the pixel bound.
oiiotool --create 8192x8192 1 -d uint8 -o "$tmp/zeros.png"
expect_error image_too_many_pixels 2 'zeros.png: the image claims 8192x8192 px, more than the 16 Mi px' track "$tmp/zeros.png" -o "$tmp/none/z.jsonl"
# OpenEXR allocates what its header declares: an attribute of 1 GiB and a data window of 10^10 px in
# files of a few hundred bytes are refused before it sees them (issue 20).
/usr/bin/python3 - "$src/fuzz/corpus/image/grey.exr" "$tmp" <<'EOF2'
import struct, sys
exr = open(sys.argv[1], "rb").read()
at = exr.index(b"pixelAspectRatio\0float\0") + len(b"pixelAspectRatio\0float\0")
open(sys.argv[2] + "/attribute.exr", "wb").write(exr[:at] + struct.pack("<i", 1 << 30) + exr[at + 4:])
at = exr.index(b"dataWindow\0box2i\0") + len(b"dataWindow\0box2i\0") + 4
open(sys.argv[2] + "/window.exr", "wb").write(exr[:at] + struct.pack("<iiii", 0, 0, 99999, 99999) + exr[at + 16:])
at = 8  # the end of the header: after the last attribute (name, type, size, value)
while exr[at] != 0:
    name_end = exr.index(b"\0", at); type_end = exr.index(b"\0", name_end + 1)
    at = type_end + 5 + struct.unpack("<i", exr[type_end + 1:type_end + 5])[0]
preview = b"thumbnail\0preview\0" + struct.pack("<iII", 8, 65535, 65535)
open(sys.argv[2] + "/preview.exr", "wb").write(exr[:at] + preview + exr[at:])
# OpenEXR reads a channel list up to its empty name and a fixed-size value by its type, whatever the
# stated size says: a list whose end is not where its size says, and a float said to be 8 bytes.
at = exr.index(b"channels\0chlist\0") + len(b"channels\0chlist\0")
size = struct.unpack("<i", exr[at:at + 4])[0]
open(sys.argv[2] + "/chlist.exr", "wb").write(exr[:at + 4 + size - 1] + b"\x01" + exr[at + 4 + size:])
at = exr.index(b"pixelAspectRatio\0float\0") + len(b"pixelAspectRatio\0float\0")
open(sys.argv[2] + "/fixed.exr", "wb").write(exr[:at] + struct.pack("<i", 8) + exr[at + 4:])
EOF2
expect_error exr_attribute_too_large 2 'attribute.exr: a damaged OpenEXR header: attribute "pixelAspectRatio" claims 1073741824 bytes' track "$tmp/attribute.exr"
expect_error exr_window_too_large 2 'window.exr: a damaged OpenEXR header: the data window claims 100000x100000 px' track "$tmp/window.exr"
printf '\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x10\0\0\0\x0c\x08\0\0\0\0\x4e\x8c\x62\x5d\x70\x61\x74\x74tEXtExif' >"$tmp/chunk.png"
expect_error png_chunk_too_large 2 'chunk.png: a damaged PNG: chunk "tEXt" claims 1885434996 bytes' track "$tmp/chunk.png"
expect_error exr_preview_too_large 2 'preview.exr: a damaged OpenEXR header: attribute "thumbnail" claims a 65535x65535 preview in 8 bytes' track "$tmp/preview.exr"
expect_error exr_channel_list_unended 2 'chlist.exr: a damaged OpenEXR header: attribute "channels": its channel list does not end at its stated' track "$tmp/chlist.exr"
expect_error exr_fixed_size_wrong 2 'fixed.exr: a damaged OpenEXR header: attribute "pixelAspectRatio" of type "float" claims 8 bytes; the type has 4' track "$tmp/fixed.exr"
expect_ok exr_frame_reads '"state": "no_pupil"' track "$src/fuzz/corpus/image/grey.exr" --json
printf '\x89PNG\r\n\x1a\n\0\0\0\rIHDRbroken' >"$tmp/broken.png"
expect_error broken_png_one_line 2 'broken.png' track "$tmp/broken.png"
test -z "$(ls -A "$tmp/frame" | grep tmp)"; check render_no_temp_files $? "temporary files left behind"
# Same scene and seed, 1 or 2 threads: the same bytes in every file.
mkdir -p "$tmp/t1" "$tmp/t2"
"$hmdsim" render "$scene" -o "$tmp/t1" --spp 2 --seed 9 --threads 1 --window 280,200,80,80 -q >/dev/null 2>&1
"$hmdsim" render "$scene" -o "$tmp/t2" --spp 2 --seed 9 --threads 2 --window 280,200,80,80 -q >/dev/null 2>&1
for f in image.png radiance.exr mask.png labels.json; do
  cmp -s "$tmp/t1/$f" "$tmp/t2/$f"; check "render_deterministic_$f" $? "$f differs between 1 and 2 threads"
done
mkdir -p "$tmp/empty"
expect_error render_bad_spp 2 '--spp must lie within' render "$scene" -o "$tmp/empty" --spp 0
expect_error render_bad_window 2 '--window: expected x,y,width,height' render "$scene" -o "$tmp/empty" --window 1,2,3
expect_error render_window_outside 2 '^hmdsim: error: --window: 600,400,100,100 does not lie inside the 640x480 image; see hmdsim render --help$' render "$scene" -o "$tmp/empty" --window 600,400,100,100
expect_error render_bad_set 2 '/headset/camera/sensor/bits' render "$scene" -o "$tmp/empty" --set 'headset.camera.sensor={"bits": 9}'
expect_error render_camera_too_large 2 "/headset/camera/resolution_px: 8192 x 4096 px is over the 16 Mi px \\(4096 x 4096\\) an eye camera may have" render "$scene" -o "$tmp/empty" --set "headset.camera.resolution_px=[8192,4096]"
expect_error render_camera_16k 2 "resolution_px: 16384 x 16384 px is over" render "$scene" -o "$tmp/empty" --set "headset.camera.resolution_px=[16384,16384]"
test -z "$(ls -A "$tmp/empty")"; check render_nothing_written_on_error $? "files written despite errors"
expect_error labels_points 2 '--points: pupil_points must lie within' labels "$scene" --points 2

# track / lens-mask / eval: a whole frame, its lens mask from the scene, the tracker's JSON line, the
# overlay, the evaluation against the frame's own labels; bad input stops with nothing written.
mkdir -p "$tmp/set/eye" "$tmp/overlay" "$tmp/none"
"$hmdsim" render "$scene" -o "$tmp/set/eye" --spp 1 --no-exr -q >/dev/null 2>"$tmp/err"
check track_render $? "render failed: $(cat "$tmp/err")"
"$hmdsim" lens-mask "$scene" -o "$tmp/mask.png" >/dev/null 2>"$tmp/err"
check lens_mask_scene $? "lens-mask failed: $(cat "$tmp/err")"
"$hmdsim" lens-mask --from-image "$tmp/set/eye/image.png" -o "$tmp/mask_img.png" >/dev/null 2>"$tmp/err"
check lens_mask_image $? "lens-mask --from-image failed: $(cat "$tmp/err")"
for m in hybrid stengel starburst threshold; do
  "$hmdsim" track "$tmp/set/eye/image.png" --lens-mask "$tmp/mask.png" --method $m -o "$tmp/r_$m.jsonl" 2>/dev/null
  check "track_$m" $? "track --method $m failed"
done
for m in hybrid stengel; do
  /usr/bin/python3 -c '
import json,sys
r=json.loads(open(sys.argv[1]).read().splitlines()[0]); L=json.load(open(sys.argv[2]))["pupil"]["ellipse"]
assert r["state"]=="visible" and r["method"]==sys.argv[3] and r["image"].endswith("eye/image.png"), r
c=r["ellipse"]["center_px"]; t=L["center_px"]
assert ((c[0]-t[0])**2+(c[1]-t[1])**2)**.5 < 1.0, (c, t)
assert len(r["ellipse"]["semi_axes_px"])==2 and "angle_deg" in r["ellipse"] and r["confidence"] > 0.9
assert len(r["glints"]) >= 20 and r["glint_ring"] and r["time_ms"] > 0' "$tmp/r_$m.jsonl" "$tmp/set/eye/labels.json" $m
  check "track_result_content_$m" $? "the $m tracker's line lacks a field or misses the labelled pupil by 1 px or more"
done
# The default is hybrid; --sequence, --candidates and --min-confidence are its own.
"$hmdsim" track "$tmp/set/eye/image.png" "$tmp/set/eye/image.png" --sequence --candidates -o "$tmp/r_seq.jsonl" 2>/dev/null
check track_sequence $? "track --sequence failed"
/usr/bin/python3 -c '
import json,sys
a,b=[json.loads(l) for l in open(sys.argv[1])]
assert a["method"]=="hybrid" and a["candidates"] and "support" in a["candidates"][0]["features"], a
assert ((a["ellipse"]["center_px"][0]-b["ellipse"]["center_px"][0])**2+(a["ellipse"]["center_px"][1]-b["ellipse"]["center_px"][1])**2)**.5 < 0.05' "$tmp/r_seq.jsonl"
check track_sequence_content $? "the second frame of a still sequence moved, or the candidates are missing"
expect_error track_sequence_method 2 '--sequence: for the hybrid method only' track "$tmp/set/eye/image.png" --method stengel --sequence -o "$tmp/none/r.jsonl"
expect_error track_confidence_range 2 '--min-confidence: expected 0 … 1' track "$tmp/set/eye/image.png" --min-confidence 2 -o "$tmp/none/r.jsonl"
# Colour frames are taken by their luma: the overlay (RGB) tracks.
"$hmdsim" track "$tmp/set/eye/image.png" --lens-mask "$tmp/mask.png" --overlay "$tmp/overlay" >/dev/null 2>&1
expect_ok track_rgb '"state"' track "$tmp/overlay/eye_image_overlay.png"
"$hmdsim" track "$tmp/set/eye/image.png" --lens-mask "$tmp/mask.png" --overlay "$tmp/overlay" >"$tmp/stdout.jsonl" 2>/dev/null
test -s "$tmp/overlay/eye_image_overlay.png"; check track_overlay $? "no overlay written"
/usr/bin/python3 -c 'import json,sys; [json.loads(l) for l in open(sys.argv[1])]' "$tmp/stdout.jsonl"
check track_stdout_jsonl $? "stdout is not JSON lines"
# gaze: the model-based gaze of the frame against its labels' eye centre and pupil (docs/gaze.md).
"$hmdsim" gaze "$tmp/set/eye/image.png" "$tmp/set/eye/image.png" --headset "$scene" -o "$tmp/gaze.jsonl" -q 2>"$tmp/err"
check gaze_runs $? "gaze failed: $(cat "$tmp/err")"
/usr/bin/python3 -c '
import json, math, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
lab = json.load(open(sys.argv[2]))
c = lab["eye"]["center_mm"]
ok = len(lines) == 2 and all(l["solved"] and l["center_from_glints"] for l in lines)
ok = ok and math.dist(lines[0]["eye_center_mm"], c) < 0.3 and abs(lines[0]["pupil_diameter_mm"] - 4.0) < 0.05
sys.exit(not ok)' "$tmp/gaze.jsonl" "$tmp/set/eye/labels.json"
check gaze_content $? "gaze: not 2 solved lines, or the eye centre over 0.3 mm / the pupil over 0.05 mm from the labels"
expect_error gaze_method 2 '--method: expected hybrid or stengel, got "starburst"' gaze "$tmp/set/eye/image.png" --headset "$scene" --method starburst -o "$tmp/none/g.jsonl"
expect_error gaze_window 2 '--window: must be at least 1 frame, got 0' gaze "$tmp/set/eye/image.png" --headset "$scene" --window 0 -o "$tmp/none/g.jsonl"
test ! -e "$tmp/none/g.jsonl"; check gaze_no_output_on_error $? "a gaze file was written despite the error"
# The user calibration (docs/gaze.md): a user with kappa 3.5° fixates 4 targets; the fit finds the
# kappa within 0.3° (measured 0.08° at spp 1), the user goes into the headset and into gaze.
expect_ok capture_gaze '"step": "gaze"' capture gaze "$scene" --set eye.kappa_horizontal_deg=3.5 --targets 4 --spp 1 -o "$tmp/gazecap" -q --json
expect_ok calibrate_gaze '"format": "hmdsim.user/1"' calibrate gaze "$tmp/gazecap" --headset "$scene" -o "$tmp/user.json" --json
/usr/bin/python3 -c '
import json, sys
u = json.load(open(sys.argv[1]))
e = u["error_vs_truth"]
ok = abs(e["kappa_horizontal_deg"]) < 0.3 and abs(e["kappa_vertical_deg"]) < 0.3 and e["eye_center_mm"] < 0.2
ok = ok and u["calibration"]["frames_used"] == 4 and 0 < u["sigma"]["kappa_horizontal_deg"] < 0.5
sys.exit(not ok)' "$tmp/user.json"
check calibrate_gaze_content $? "calibrate gaze: kappa over 0.3 deg or the centre over 0.2 mm from the truth, or frames lost"
expect_ok calibrate_headset_user '"user"' calibrate headset "$scene" --user "$tmp/user.json" -o "$tmp/headset_user.json" --json
/usr/bin/python3 -c '
import json, sys
h, u = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
sys.exit(not (h["eye"]["kappa_horizontal_deg"] == u["kappa_horizontal_deg"] and h["eye"]["center_mm"] == u["eye_center_mm"]))' "$tmp/headset_user.json" "$tmp/user.json"
check calibrate_headset_user_content $? "the calibrated headset does not carry the user's kappa and eye centre"
expect_ok gaze_user '"solved": true' gaze "$tmp/gazecap/fixation_00.png" --headset "$scene" --user "$tmp/user.json" --json -q
# Pupils alone (docs/gaze.md, "Pupils alone"): the 4 fixations as a recording, glints ignored; the
# centre is refitted from their pupils at the 4th frame and stays near the truth (the scene's eye).
"$hmdsim" gaze "$tmp"/gazecap/fixation_0[0-3].png --headset "$scene" --user "$tmp/user.json" --pupils-only --window 4 -o "$tmp/pupils.jsonl" -q 2>"$tmp/err"
check gaze_pupils_only_runs $? "gaze --pupils-only failed: $(cat "$tmp/err")"
/usr/bin/python3 -c '
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
h = json.load(open(sys.argv[2]))
last = lines[-1]
d = sum((a - b) ** 2 for a, b in zip(last["eye_center_mm"], h["eye"]["center_mm"])) ** 0.5
print("pupils-only centre off the truth by %.3f mm" % d, file=sys.stderr)
sys.exit(not (len(lines) == 4 and all(l["solved"] for l in lines) and not lines[2]["center_from_pupils"]
              and last["center_from_pupils"] and last["window_frames"] == 4 and last["glints_used"] == 0 and d < 0.5))' "$tmp/pupils.jsonl" "$scene"
check gaze_pupils_only_content $? "gaze --pupils-only: not 4 solved lines refitted at the 4th, or its centre over 0.5 mm off"
expect_error gaze_pupils_alone 2 '--pupils-only: needs the frames as one recording .*not --frames-alone' gaze "$tmp/gazecap/fixation_00.png" --headset "$scene" --pupils-only --frames-alone -o "$tmp/none/g.jsonl"
expect_error gaze_pupils_window 2 '--window: must be at least 3 frames with --pupils-only, got 2' gaze "$tmp/gazecap/fixation_00.png" --headset "$scene" --pupils-only --window 2 -o "$tmp/none/g.jsonl"
expect_error capture_gaze_targets 2 '--targets: give 5 \(the centre and the corners\) or a square from 4 to 25, not 7' capture gaze "$scene" --targets 7 -o "$tmp/none/cap"
test ! -e "$tmp/none/cap"; check capture_gaze_no_output_on_error $? "a capture set was written despite the error"
/usr/bin/python3 -c 'import json,sys; u=json.load(open(sys.argv[1])); u["cornea_anterior_radius_mm"]=3.0; json.dump(u, open(sys.argv[2], "w"))' "$tmp/user.json" "$tmp/bad_user.json"
expect_error user_file_range 2 'bad_user.json:.*cornea_anterior_radius_mm must lie within \[6.5, 9.5\] \(a human eye\), got 3' gaze "$tmp/gazecap/fixation_00.png" --headset "$scene" --user "$tmp/bad_user.json"
expect_error user_file_side 2 'user.json: the user file is for the right eye, the headset models the left' gaze "$tmp/gazecap/fixation_00.png" --headset "$src/scenes/stengel2015-left.json" --user "$tmp/user.json"
expect_ok eval_pupil '"detection_rate"' eval pupil --results "$tmp/r_stengel.jsonl" --labels "$tmp/set" --json
# Against a ground-truth table: the frame's own label, written as a user would.
/usr/bin/python3 -c '
import json,sys
e=json.load(open(sys.argv[1]))["pupil"]["ellipse"]
print("image_path,cx,cy,major,minor,angle_deg,state")
print("eye/image.png,%r,%r,%r,%r,%r,visible" % (e["center_px"][0], e["center_px"][1], 2*e["semi_axes_px"][0], 2*e["semi_axes_px"][1], e["angle_deg"] % 180))' "$tmp/set/eye/labels.json" >"$tmp/set/gt.csv"
expect_ok eval_pupil_table '"truth": "table"' eval pupil --results "$tmp/r_hybrid.jsonl" --gt "$tmp/set/gt.csv" --json
"$hmdsim" eval pupil --results "$tmp/r_hybrid.jsonl" --gt "$tmp/set/gt.csv" | grep -q "^visible  *1  *1 .*100.0%"
check eval_pupil_table_text $? "the table evaluation does not find the one visible frame within 2 px"
# An image name over 255 bytes (found by fuzzing): the file system cannot resolve it, and the table
# and the results still match it by name instead of an internal error.
long=$(printf 'a%.0s' $(seq 300)).png
printf '{"image":"%s","method":"hybrid","state":"no_pupil","ellipse":null,"confidence":0.0,"time_ms":2.0}\n' "$tmp/$long" >"$tmp/long.jsonl"
printf 'image_path,cx,cy,major,minor,angle_deg\n%s,,,,,\n' "$long" >"$tmp/long_gt.csv"
expect_ok eval_table_long_name '"truth": "table"' eval pupil --results "$tmp/long.jsonl" --gt "$tmp/long_gt.csv" --json
# Paths the system refuses (a name over 255 bytes) are the user's error, whichever call meets them.
expect_error dataset_long_name 2 '^hmdsim: error: ".*aaaa.png.json": File name too long$' dataset "$tmp/$long.json" -o "$tmp/none_ds"
expect_error pipeline_long_name 2 'File name too long$' pipeline -o "$tmp/$long/x"
printf 'image_path,cx,cy\n' >"$tmp/bad_gt.csv"
expect_error eval_table_header 2 'bad_gt.csv:1: expected the header image_path,cx,cy,major,minor,angle_deg' eval pupil --results "$tmp/r_hybrid.jsonl" --gt "$tmp/bad_gt.csv"
expect_error eval_both 2 'give either --labels DIR or --gt TABLE' eval pupil --results "$tmp/r_hybrid.jsonl" --gt "$tmp/set/gt.csv" --labels "$tmp/set"
# Perturbed frames: the same labels, another image, reproducible.
"$hmdsim" eval perturb "$tmp/set" -o "$tmp/set_p" --seed 3 -q >/dev/null 2>"$tmp/err"
check eval_perturb $? "eval perturb failed: $(cat "$tmp/err")"
cmp -s "$tmp/set/eye/labels.json" "$tmp/set_p/eye/labels.json" && ! cmp -s "$tmp/set/eye/image.png" "$tmp/set_p/eye/image.png" && test -s "$tmp/set_p/perturbation.json"
check eval_perturb_content $? "the perturbed set changed the labels or kept the image"
"$hmdsim" eval perturb "$tmp/set" -o "$tmp/set_p2" --seed 3 -q >/dev/null 2>&1
cmp -s "$tmp/set_p/eye/image.png" "$tmp/set_p2/eye/image.png"; check eval_perturb_reproducible $? "the same seed gave another image"
expect_error eval_perturb_self 2 'must not overwrite its source' eval perturb "$tmp/set" -o "$tmp/set"
"$hmdsim" eval pupil --results "$tmp/r_stengel.jsonl" --labels "$tmp/set" | grep -q "^visible  *1  *1 "
check eval_pupil_table $? "the table does not show the one visible frame"
# The shape prior: a pupil the lower lid leaves 42 % of, tracked against the headset's optics.
mkdir -p "$tmp/set/lid"
"$hmdsim" render "$scene" -o "$tmp/set/lid" --spp 1 --no-exr -q --set eye.yaw_deg=17.96 --set eye.pitch_deg=-0.67 \
  --set eye.pupil_diameter_mm=2.63 --set eye.eyelid_openness=0.27 >/dev/null 2>"$tmp/err"
check track_lid_render $? "render failed: $(cat "$tmp/err")"
"$hmdsim" track "$tmp/set/lid/image.png" --lens-mask "$tmp/mask.png" --method stengel --headset "$scene" -o "$tmp/r_prior.jsonl" 2>/dev/null
check track_headset $? "track --headset failed"
/usr/bin/python3 -c '
import json,sys
r=json.loads(open(sys.argv[1]).read()); L=json.load(open(sys.argv[2]))["pupil"]
assert L["visibility"]["state"]=="partially_occluded", L["visibility"]
c=r["ellipse"]["center_px"]; t=L["ellipse"]["center_px"]
assert ((c[0]-t[0])**2+(c[1]-t[1])**2)**.5 < 2.0, (c, t)' "$tmp/r_prior.jsonl" "$tmp/set/lid/labels.json"
check track_headset_result $? "the shape prior misses the lid-cut pupil by 2 px or more"
expect_error track_headset_method 2 '--headset: the shape prior is for the stengel method only' track "$tmp/set/lid/image.png" --method starburst --headset "$scene" -o "$tmp/none/r.jsonl"
expect_error track_headset_missing 2 'nope.json' track "$tmp/set/lid/image.png" --method stengel --headset "$tmp/nope.json" -o "$tmp/none/r.jsonl"
expect_error track_headset_size 2 'the headset.s eye camera is 320x240 px but .* is 640x480' track "$tmp/set/lid/image.png" --method stengel --headset "$scene" --set 'headset.camera.resolution_px=[320,240]' -o "$tmp/none/r.jsonl"
expect_error track_headset_blind 2 'stengel2015.json: pupil shape prior: 0 traced pupils for 45 polynomial terms' track "$tmp/set/lid/image.png" --method stengel --headset "$scene" --set 'headset.camera.look_at_mm=[140,0,20]' -o "$tmp/none/r.jsonl"
expect_error track_set_alone 2 '--set: overrides are for a headset' track "$tmp/set/lid/image.png" --set eye.yaw_deg=1 -o "$tmp/none/r.jsonl"
expect_error track_missing 2 'nope.png: cannot read the image' track "$tmp/nope.png" -o "$tmp/none/r.jsonl"
/usr/bin/python3 -c '
import struct,zlib,sys
def chunk(t,d): return struct.pack(">I",len(d))+t+d+struct.pack(">I",zlib.crc32(t+d)&0xffffffff)
raw=b"".join(b"\0"+bytes([255]*8) for _ in range(6))
open(sys.argv[1],"wb").write(b"\x89PNG\r\n\x1a\n"+chunk(b"IHDR",struct.pack(">IIBBBBB",8,6,8,0,0,0,0))+chunk(b"IDAT",zlib.compress(raw))+chunk(b"IEND",b""))' "$tmp/small.png"
expect_error track_mask_size 2 'small.png: the lens mask is 8x6 px but the frames are 640x480' track "$tmp/set/eye/image.png" --lens-mask "$tmp/small.png" -o "$tmp/none/r.jsonl"
expect_error track_frame_size 2 'small.png: the frame is 8x6 px but .* is 640x480' track "$tmp/set/eye/image.png" "$tmp/small.png" -o "$tmp/none/r.jsonl"
expect_error gaze_frame_size 2 'small.png: the frame is 8x6 px but the headset.s eye camera .* is 640x480' gaze "$tmp/small.png" --headset "$scene" -o "$tmp/none/g.jsonl"
: >"$tmp/empty.png"
expect_error track_empty 2 'empty.png: cannot read the image' track "$tmp/empty.png" -o "$tmp/none/r.jsonl"
expect_error track_bad_method 2 '--method: expected hybrid, stengel, starburst or threshold' track "$tmp/set/eye/image.png" --method hough
expect_error track_bad_center 2 '--eye-center: expected x,y' track "$tmp/set/eye/image.png" --method stengel --eye-center 3
expect_error track_center_method 2 '--eye-center: p_E is for the stengel method only' track "$tmp/set/eye/image.png" --eye-center 3,4
"$hmdsim" track "$tmp/set/eye/image.png" --overlay "$tmp/new_overlay/dir" >/dev/null 2>&1 && ls "$tmp"/new_overlay/dir/*_overlay.png >/dev/null 2>&1
check track_makes_overlay_dir $? "track --overlay did not create the folder and draw the frame"
test -z "$(ls -A "$tmp/none")"; check track_nothing_written_on_error $? "files written despite errors"
printf '{"image": "x"}\n' >"$tmp/bad.jsonl"
expect_error eval_bad_line 2 'bad.jsonl:1: not a tracker result' eval pupil --results "$tmp/bad.jsonl" --labels "$tmp/set"
expect_error eval_no_labels 2 'labels.json: cannot read the label file' eval pupil --results "$tmp/r_stengel.jsonl" --labels "$tmp/none"
expect_error pupil_set_frames 2 '--frames: must be at least 1' eval pupil-set "$scene" -o "$tmp/none/set" --frames 0
expect_error lens_mask_both 2 'give either SCENE or --from-image' lens-mask -o "$tmp/none/m.png"

expect_error unknown_material 2 'unknown material "unobtainium"' optics ior unobtainium --wavelength-nm 830
expect_error ior_range 2 'outside pmma' optics ior pmma --wavelength-nm 2000
expect_error bad_vector 2 '^hmdsim: error: --dir: expected three' optics trace "$dk1" --dir 0,0
expect_error zero_dir 2 '--dir: the direction must be non-zero' optics trace "$dk1" --dir 0,0,0
expect_error nan_origin 2 '--origin-mm: expected three finite' optics trace "$dk1" --origin-mm nan,0,0
expect_error missing_file 2 '/nonexistent/system.json: cannot open file' optics paraxial /nonexistent/system.json
expect_error wavelength_range 2 '--wavelength-nm: 300 nm is outside medium "pmma"' optics paraxial "$dk1" --wavelength-nm 300
printf '{"format": "hmdsim.system/1", "name": "x", "design_wavelength_nm": 589,\n "surfaces": [{"type": "sphere", "radius_mm": "big", "medium": "air"}]}\n' >"$tmp/bad.json"
expect_error bad_file 2 "bad.json:2:47: /surfaces/0/radius_mm: expected a number" optics paraxial "$tmp/bad.json"
printf '{"format": "hmdsim.system/1", "name": "plate", "design_wavelength_nm": 589, "surfaces": [{"type": "plane", "thickness_mm": 2, "medium": "bk7"}, {"type": "plane", "medium": "air"}]}' >"$tmp/plate.json"
expect_error afocal 2 'no optical power' optics paraxial "$tmp/plate.json" --json
printf '{"format": "hmdsim.system/1", "name": "x", "design_wavelength_nm": 589,\n "surfaces": [{"type": "sphere", "radius_mm": 1e400, "medium": "air"}]}' >"$tmp/huge.json"
expect_error number_overflow 2 "huge.json:2:47: /surfaces/0/radius_mm: number 1e400 is out of range \\(too large for a double\\)$" optics paraxial "$tmp/huge.json"
expect_error directory 2 'is a directory' optics paraxial "$tmp"
: >"$tmp/empty.json"
expect_error empty_file 2 'empty.json:1:1: invalid JSON' optics paraxial "$tmp/empty.json"
expect_error nan_wavelength 2 '^hmdsim: error: --wavelength-nm: nan is not a number; see hmdsim optics paraxial --help$' optics paraxial "$dk1" --wavelength-nm nan
expect_error missing_argument 2 'FILE is required' optics paraxial
printf '{"format": "hmdsim.system/1", "name": "a\\nb", "nam\\u0065": "dup", "design_wavelength_nm": 589, "surfaces": []}' >"$tmp/dup.json"
expect_error escaped_duplicate 2 'dup.json:1:47: /name: duplicate key "name"' optics paraxial "$tmp/dup.json"
printf '\xef\xbb\xbf{"format": "hmdsim.system/1", "format": "x"}' >"$tmp/bom.json"
expect_error bom 2 'bom.json:1:31: /format: duplicate key' optics paraxial "$tmp/bom.json"
/usr/bin/python3 -c "print('['*30000 + ']'*30000)" >"$tmp/deep.json"
expect_error deep 2 'deep.json:1:257: invalid JSON: nested deeper than 256' optics paraxial "$tmp/deep.json"
printf '{"format": "hmdsim.system/1", "name": "x", "design_wavelength_nm": 589, "surfaces": [{"type": "plane", "medium": "bk\\n8"}]}' >"$tmp/newline.json"
expect_error newline_in_name 2 'unknown medium "bk\\n8"' optics paraxial "$tmp/newline.json"
expect_error bad_flag 2 'no-such-flag' optics paraxial "$gle" --no-such-flag

# Gaze LUTs (docs/lut-format.md).
headset=$src/scenes/stengel2015.json
expect_ok lut_build '"samples": [0-9]+' lut build "$headset" -o "$tmp/gaze.lut" --samples 300 --csv "$tmp/gaze.csv" --json
check lut_csv $(( $(grep -c '^sample,' "$tmp/gaze.csv") < 100 )) "the CSV export has too few samples"
expect_ok lut_query '"inside": true' lut query "$tmp/gaze.lut" --pupil-px 342,239.5 --headset "$headset" --json
expect_ok lut_query_outside '"inside": false' lut query "$tmp/gaze.lut" --pupil-px 5,5 --json
expect_ok lut_inspect '"median_deg"' lut inspect "$tmp/gaze.lut" -o "$tmp/lut.png" --headset "$headset" --check 50 --json
check lut_png $(( $(head -c 4 "$tmp/lut.png" | od -An -c | tr -d ' ' | grep -c PNG) != 1 )) "no PNG written"
expect_ok lut_build_left '"eye": "left"' lut build "$src/scenes/stengel2015-left.json" --eye left -o "$tmp/left.lut" --samples 100 --json
expect_error lut_wrong_eye 2 'models the right eye, not the left' lut build "$headset" -o "$tmp/x.lut" --eye left
expect_error lut_few_samples 2 'samples must lie within 3 … 100000' lut build "$headset" -o "$tmp/x.lut" --samples 2
expect_error lut_many_samples 2 'samples must lie within 3 … 100000' lut build "$headset" -o "$tmp/x.lut" --samples 100000000
check lut_no_output $(( $(ls "$tmp"/x.lut* 2>/dev/null | wc -l) != 0 )) "a failed build left a file"
expect_error lut_bad_pupil 2 '--pupil-px: expected x,y' lut query "$tmp/gaze.lut" --pupil-px 3
expect_error lut_wrong_headset 2 'gaze.lut: built for headset .*not for this headset' lut query "$tmp/gaze.lut" --pupil-px 1,1 --headset "$gle"
head -c 100 "$tmp/gaze.lut" >"$tmp/short.lut"
expect_error lut_truncated 2 'short.lut: truncated' lut query "$tmp/short.lut" --pupil-px 1,1
/usr/bin/python3 -c "import sys; b=bytearray(open(sys.argv[1],'rb').read()); b[-7]^=1; open(sys.argv[2],'wb').write(b)" "$tmp/gaze.lut" "$tmp/flip.lut"
expect_error lut_corrupt 2 'flip.lut: corrupt: the CRC-32 checksum' lut query "$tmp/flip.lut" --pupil-px 1,1
expect_error lut_not_lut 2 'not a gaze LUT file' lut query "$headset" --pupil-px 1,1
expect_ok eval_gaze '"median_deg"' eval gaze "$headset" --lut "$tmp/gaze.lut" --targets 4 -o "$tmp/gaze_eval" --json -q
check eval_gaze_files $(( $(ls "$tmp/gaze_eval/gaze_eval.json" "$tmp/gaze_eval/gaze_error.png" 2>/dev/null | wc -l) != 2 )) "gaze_eval.json or gaze_error.png missing"
expect_error eval_gaze_targets 2 'eval gaze: targets must be at least 1' eval gaze "$headset" --lut "$tmp/gaze.lut" --targets 0
expect_error eval_gaze_bad_lut 2 'short.lut: truncated' eval gaze "$headset" --lut "$tmp/short.lut"
expect_error lut_check_needs_headset 2 '--check: give the headset, the scene the table was built from' lut inspect "$tmp/gaze.lut" -o "$tmp/y.png" --check 5

# eval gaze with a table from another headset file (as the pipeline evaluates a calibrated LUT on
# the true headset), and a baseline table on the same frames.
expect_ok eval_gaze_baseline '"baseline"' eval gaze "$headset" --lut "$tmp/gaze.lut" --baseline-lut "$tmp/gaze.lut" --baseline-headset "$headset" --targets 2 --json -q
/usr/bin/python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); sys.exit(d["baseline"]["summary"] != d["summary"])' "$tmp/out"
check eval_gaze_baseline_same $? "the same table as baseline scored differently on the same frames"
expect_error eval_gaze_lut_headset 2 'gaze.lut: built for headset .*not for this headset' eval gaze "$headset" --lut "$tmp/gaze.lut" --lut-headset "$gle" --targets 2
# A slipped headset: the table loses degrees, the model-based gaze (pupil and glints through the
# optics) keeps the eye's new centre (docs/gaze.md).
expect_ok eval_gaze_slip '"model_gaze_sequence"' eval gaze "$headset" --lut "$tmp/gaze.lut" --targets 2 --slip 0.5,-0.8,1.0 --model-gaze --json -q
/usr/bin/python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); sys.exit(not (d["summary"]["median_deg"] > 3 and d["model_gaze"]["summary"]["max_deg"] < 1 and d["model_gaze"]["summary"]["eye_center_error_mm"]["p95"] < 0.5))' "$tmp/out"
check eval_gaze_slip_model $? "the table did not lose degrees to the slip, or the model-based gaze did not keep within 1 deg"
/usr/bin/python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); t=d["per_target"][0]; sys.exit(not ("model_gaze_pupils" in d and "optical_axis_error_deg" in d["model_gaze"]["per_target"][0] and len(d["camera"]["camera_from_hmd_through_mirror"]) == 4 and t["truth"]["pupil_diameter_mm"] > 0 and len(t["pupil_ellipse"]["axes_px"]) == 2))' "$tmp/out"
check eval_gaze_exports $? "eval gaze --model-gaze lacks the pupils-alone evaluation, the truth, the ellipses or the camera through the mirror"
expect_error eval_gaze_method 2 '--method: expected stengel or hybrid, got "starburst"' eval gaze "$headset" --lut "$tmp/gaze.lut" --method starburst
expect_error eval_gaze_slip_count 2 '--slip: expected dx,dy,dz in mm or dx,dy,dz,yaw,pitch' eval gaze "$headset" --lut "$tmp/gaze.lut" --slip 1,2
expect_error eval_gaze_slip_nan 2 '--slip: expected dx,dy,dz' eval gaze "$headset" --lut "$tmp/gaze.lut" --slip 1,nan,0
expect_error eval_gaze_slip_far 2 'eval gaze: slip must be within 10 mm and 10 deg' eval gaze "$headset" --lut "$tmp/gaze.lut" --slip 0,0,20
expect_error eval_gaze_ablation_name 2 '--model-ablation: expected lens or cornea, got "mirror"' eval gaze "$headset" --lut "$tmp/gaze.lut" --model-gaze --model-ablation mirror
expect_error eval_gaze_ablation_alone 2 '--model-ablation: is for --model-gaze' eval gaze "$headset" --lut "$tmp/gaze.lut" --model-ablation lens
expect_error eval_gaze_baseline_alone 2 '--baseline-headset: missing: the headset file the baseline LUT was built from' eval gaze "$headset" --lut "$tmp/gaze.lut" --baseline-lut "$tmp/gaze.lut"

# The pipeline (docs/pipeline.md): every input is checked before any work, and nothing is written.
expect_error pipeline_three 2 'give one headset scene per eye \(one or two files\), got 3' pipeline "$headset" "$headset" "$headset" -o "$tmp/pl"
expect_error pipeline_same_eye 2 'stengel2015.json: /eye/side: .* is the right eye already' pipeline "$headset" "$headset" -o "$tmp/pl"
expect_error pipeline_missing 2 'nothing.json' pipeline "$tmp/nothing.json" -o "$tmp/pl"
echo '{"format": "hmdsim.tolerances/1", "tolerances": {"lens_ior": -0.1}}' >"$tmp/tol.json"
expect_error pipeline_tolerance 2 'tol.json:1:[0-9]+: /tolerances/lens_ior: lens_ior is a 1-sigma tolerance' pipeline -o "$tmp/pl" --tolerances "$tmp/tol.json"
expect_error pipeline_targets 2 '--targets: targets must be at least 1' pipeline -o "$tmp/pl" --targets 0
check pipeline_nothing_written $(( $(ls -d "$tmp/pl" 2>/dev/null | wc -l) != 0 )) "a refused pipeline created its output directory"
mkdir -p "$tmp/busy"; echo x >"$tmp/busy/notes.txt"
expect_error pipeline_busy_folder 2 'busy: not empty and not an earlier pipeline.s output' pipeline -o "$tmp/busy"

# Calibration step 1: the eye camera (docs/calibration.md).
"$hmdsim" capture camera "$headset" -o "$tmp/cap" --views 6 -q \
  --set 'headset.camera.distortion={"k1":-0.1,"p1":0.001}' >/dev/null 2>"$tmp/err"
check capture_camera $? "capture camera failed: $(cat "$tmp/err")"
check capture_camera_files $(( $(ls "$tmp"/cap/view_*.png | wc -l) != 6 )) "want 6 views"
expect_ok calibrate_camera '"error_vs_truth"' calibrate camera "$tmp/cap" -o "$tmp/camera.json" --overlay "$tmp/cap_overlay" --json
check calibrate_camera_file $(( $(grep -c '"fx"' "$tmp/camera.json") < 1 )) "camera.json has no intrinsics"
check calibrate_camera_overlay $(( $(ls "$tmp"/cap_overlay/view_*.png | wc -l) < 3 )) "overlays missing"
expect_ok calibrate_camera_images '"rms_px"' calibrate camera "$tmp"/cap/view_0[0-5].png --pattern circles --grid 11x8 --pitch-mm 3.5 --json
oiiotool --create 640x480 1 -d uint8 -o "$tmp/black.png" && cp "$tmp/black.png" "$tmp/black2.png" && cp "$tmp/black.png" "$tmp/black3.png"
expect_error calibrate_camera_black 2 'the 11x8 circle grid was found in 0 of 3 images' calibrate camera "$tmp"/black*.png -o "$tmp/none.json"
oiiotool --create 320x240 1 -d uint8 -o "$tmp/small.png"
expect_error calibrate_camera_size 2 'small.png: 320x240 px, but the first image.s resolution is 640x480' calibrate camera "$tmp/cap/view_00.png" "$tmp/small.png" -o "$tmp/none.json"
expect_error calibrate_camera_grid 2 '--grid: expected COLUMNSxROWS' calibrate camera "$tmp/cap/view_00.png" --grid 9by6
expect_error calibrate_camera_set_flags 2 'capture.json gives the target' calibrate camera "$tmp/cap" --grid 9x6
expect_error calibrate_camera_parity 2 'one odd and one even' calibrate camera "$tmp/cap/view_00.png" --pattern checkerboard --grid 8x6
expect_error calibrate_camera_missing 2 'nothing.png' calibrate camera "$tmp/nothing.png" "$tmp/cap/view_00.png" "$tmp/cap/view_01.png"
check calibrate_camera_no_output $(( $(ls "$tmp"/none.json* 2>/dev/null | wc -l) != 0 )) "a failed calibration left a file"

# Calibration step 2: the camera's pose from the display pattern, then the mirror's.
# The camera of camera.json in every capture from here on.
distorted='headset.camera.distortion={"k1":-0.1,"p1":0.001}'
"$hmdsim" capture camera-pose "$headset" -o "$tmp/pose_set" --frames 1 --set 'headset.hot_mirror.tilt_deg=19.7' --set "$distorted" >/dev/null 2>"$tmp/err"
check capture_camera_pose $? "capture camera-pose failed: $(cat "$tmp/err")"
"$hmdsim" capture mirror "$headset" -o "$tmp/mirror_set" --frames 1 --set 'headset.hot_mirror.tilt_deg=19.7' --set "$distorted" >/dev/null 2>"$tmp/err"
check capture_mirror $? "capture mirror failed: $(cat "$tmp/err")"
expect_ok calibrate_camera_pose '"error_vs_truth"' calibrate camera-pose "$tmp/pose_set" --camera "$tmp/camera.json" -o "$tmp/pose.json" --json
expect_ok calibrate_mirror '"tilt_deg": 19\.[67]' calibrate mirror "$tmp/mirror_set" --camera "$tmp/camera.json" --camera-pose "$tmp/pose.json" -o "$tmp/mirror.json" --json
expect_error calibrate_mirror_wrong_set 2 'pose_set/capture.json: /step: a camera-pose set, not a mirror set' calibrate mirror "$tmp/pose_set" --camera "$tmp/camera.json" --camera-pose "$tmp/pose.json" -o "$tmp/none_mirror.json"
expect_error calibrate_mirror_wrong_file 2 'camera.json:.*/format: expected "hmdsim.camera-pose/1"' calibrate mirror "$tmp/mirror_set" --camera "$tmp/camera.json" --camera-pose "$tmp/camera.json" -o "$tmp/none_mirror.json"
expect_error calibrate_pose_no_camera 2 'nothing.json' calibrate camera-pose "$tmp/pose_set" --camera "$tmp/nothing.json" -o "$tmp/none_mirror.json"
expect_error capture_mirror_too_big 2 'does not fit in the camera.s view' capture mirror "$headset" -o "$tmp/none_mirror_set" --pitch-mm 9
check calibrate_pose_no_output $(( $(ls -d "$tmp"/none_mirror* 2>/dev/null | wc -l) != 0 )) "a failed pose step left a file"

# Calibration step 5: the lens holder's pose from its reflective ring (the camera and mirror of step 2).
"$hmdsim" capture lens-holder "$headset" -o "$tmp/holder_set" --spp 4 --set 'headset.hot_mirror.tilt_deg=19.7' --set "$distorted" \
  --set 'headset.lens.eye_side_vertex_mm=[33.0,-0.5,52.5]' --set 'headset.lens.yaw_deg=1.0' >/dev/null 2>"$tmp/err"
check capture_lens_holder $? "capture lens-holder failed: $(cat "$tmp/err")"
holder_flags=(--nominal "$headset" --camera "$tmp/camera.json" --camera-pose "$tmp/pose.json" --mirror "$tmp/mirror.json")
expect_ok calibrate_lens_holder '"ring_center_mm": 0\.0' calibrate lens-holder "$tmp/holder_set" "${holder_flags[@]}" -o "$tmp/holder.json" --overlay "$tmp/holder_overlay" --json
check calibrate_lens_holder_overlay $(( $(ls "$tmp"/holder_overlay/frame_00.png 2>/dev/null | wc -l) != 1 )) "no lens-holder overlay"
expect_error calibrate_lens_holder_wrong_set 2 'pose_set/capture.json: /step: a camera-pose set, not a lens-holder set' calibrate lens-holder "$tmp/pose_set" "${holder_flags[@]}" -o "$tmp/none_holder.json"
mkdir -p "$tmp/black_holder_set"
cp "$tmp/holder_set/capture.json" "$tmp/black_holder_set/" && cp "$tmp/black.png" "$tmp/black_holder_set/frame_00.png"
expect_error calibrate_lens_holder_black 2 'black_holder_set/frame_00.png: no bright region of 500 px or more' calibrate lens-holder "$tmp/black_holder_set" "${holder_flags[@]}" -o "$tmp/none_holder.json"
mkdir -p "$tmp/small_holder_set" && cp "$tmp/holder_set/capture.json" "$tmp/small_holder_set/" && cp "$tmp/small.png" "$tmp/small_holder_set/frame_00.png"
expect_error calibrate_lens_holder_size 2 'frame_00.png: 320x240 px, but the calibrated camera.s resolution is 640x480' calibrate lens-holder "$tmp/small_holder_set" "${holder_flags[@]}" -o "$tmp/none_holder.json"
expect_error calibrate_lens_holder_wrong_mirror 2 'pose.json:.*/format: expected "hmdsim.mirror-pose/1"' calibrate lens-holder "$tmp/holder_set" --nominal "$headset" --camera "$tmp/camera.json" --camera-pose "$tmp/pose.json" --mirror "$tmp/pose.json" -o "$tmp/none_holder.json"
expect_error capture_lens_holder_no_lights 2 'ring_lights/positions_mm.*expected a list of 1 to 64' capture lens-holder "$headset" -o "$tmp/none_holder_set" --set 'headset.ring_lights.positions_mm=[]'
check calibrate_lens_holder_no_output $(( $(ls -d "$tmp"/none_holder* 2>/dev/null | wc -l) != 0 )) "a failed lens-holder step left a file"

# Calibration step 6: the eye, from the registration loop's frames and a glint LUT.
"$hmdsim" capture eye "$headset" -o "$tmp/eye_set" --spp 1 -q --set 'eye.center_mm=[32.5,0.3,79.0]' >/dev/null 2>"$tmp/err"
check capture_eye $? "capture eye failed: $(cat "$tmp/err")"
expect_error calibrate_gaze_wrong_set 2 'capture.json: /step: an eye set, not a gaze set' calibrate gaze "$tmp/eye_set" --headset "$headset"
small_lut=(--render-spp 0 --half-range-xy-mm 1 --step-xy-mm 1 --half-range-z-mm 1 --step-z-mm 1 -q)
expect_ok lut_glint '"nodes": 27' lut glint "$headset" -o "$tmp/glint.json" "${small_lut[@]}" --check 3 --json
expect_ok calibrate_eye '"eye_to_lens_mm": -?0\.[01]' calibrate eye "$tmp/eye_set" --headset "$headset" --glint-lut "$tmp/glint.json" -o "$tmp/eye.json" --overlay "$tmp/eye_overlay" --json
check calibrate_eye_overlay $(( $(ls "$tmp"/eye_overlay/*.png 2>/dev/null | wc -l) != 1 )) "no eye overlay"
mkdir -p "$tmp/real_eye_set" && cp "$(ls "$tmp"/eye_set/step_*.png | tail -1)" "$tmp/real_eye_set/registered.png"
printf '{"format": "hmdsim.capture/1", "step": "eye", "images": ["registered.png"]}\n' >"$tmp/real_eye_set/capture.json"
expect_ok calibrate_eye_real_set '"registration_steps": 1' calibrate eye "$tmp/real_eye_set" --headset "$headset" --glint-lut "$tmp/glint.json" --json
# Confined inputs (issue 20): a capture set names images inside its folder; ../ or an absolute path is
# refused by entry unless --allow-outside-refs (before the subcommand) allows it.
mkdir -p "$tmp/outside_eye_set"
printf '{"format": "hmdsim.capture/1", "step": "eye", "images": ["../real_eye_set/registered.png"]}\n' >"$tmp/outside_eye_set/capture.json"
expect_error capture_image_outside 2 'outside_eye_set/capture.json:1:[0-9]+: /images: entry 0: ".*real_eye_set/registered.png" lies outside' calibrate eye "$tmp/outside_eye_set" --headset "$headset" --glint-lut "$tmp/glint.json"
printf '{"format": "hmdsim.capture/1", "step": "eye", "images": ["/etc/passwd"]}\n' >"$tmp/outside_eye_set/capture.json"
expect_error capture_image_absolute 2 '/images: entry 0: "/etc/passwd" lies outside' calibrate eye "$tmp/outside_eye_set" --headset "$headset" --glint-lut "$tmp/glint.json"
printf '{"format": "hmdsim.capture/1", "step": "eye", "images": ["../real_eye_set/registered.png"]}\n' >"$tmp/outside_eye_set/capture.json"
expect_ok capture_image_outside_allowed '"registration_steps": 1' --allow-outside-refs calibrate eye "$tmp/outside_eye_set" --headset "$headset" --glint-lut "$tmp/glint.json" --json
expect_ok capture_image_outside_allowed_after '"registration_steps": 1' calibrate eye "$tmp/outside_eye_set" --headset "$headset" --glint-lut "$tmp/glint.json" --json --allow-outside-refs
# A 30 KB manifest naming one image 1001 times: a step would read (and a camera fit keep) each.
/usr/bin/python3 -c 'import json,sys; json.dump({"format": "hmdsim.capture/1", "step": "eye", "images": ["registered.png"] * 1001}, open(sys.argv[1], "w"))' "$tmp/real_eye_set/many.json"
expect_error capture_too_many_images 2 'many.json:1:[0-9]+: /images: 1001 images, more than the 1000 a capture set may name' calibrate eye "$tmp/real_eye_set/many.json" --headset "$headset" --glint-lut "$tmp/glint.json"
expect_error calibrate_eye_wrong_set 2 'a camera-pose set, not an eye set' calibrate eye "$tmp/pose_set" --headset "$headset" --glint-lut "$tmp/glint.json" -o "$tmp/none_eye.json"
expect_error calibrate_eye_other_headset 2 'glint.json:.*/headset_hash: built for headset .*, not for this headset' calibrate eye "$tmp/eye_set" --headset "$src/scenes/stengel2015-left.json" --glint-lut "$tmp/glint.json" -o "$tmp/none_eye.json"
mkdir -p "$tmp/black_eye_set" && cp "$tmp/eye_set/capture.json" "$tmp/black_eye_set/"
for f in "$tmp"/eye_set/step_*.png; do cp "$tmp/black.png" "$tmp/black_eye_set/$(basename "$f")"; done
expect_error calibrate_eye_black 2 'no lit lens region to take the lens mask from' calibrate eye "$tmp/black_eye_set" --headset "$headset" --glint-lut "$tmp/glint.json" -o "$tmp/none_eye.json"
mkdir -p "$tmp/small_eye_set" && cp "$tmp/eye_set/capture.json" "$tmp/small_eye_set/"
for f in "$tmp"/eye_set/step_*.png; do cp "$tmp/small.png" "$tmp/small_eye_set/$(basename "$f")"; done
expect_error calibrate_eye_size 2 'step_0[0-9].png: 320x240 px, but the headset.s camera is 640x480' calibrate eye "$tmp/small_eye_set" --headset "$headset" --glint-lut "$tmp/glint.json" -o "$tmp/none_eye.json"
expect_error calibrate_eye_not_lut 2 'pose.json:.*/format: expected "hmdsim.glint-lut/1"' calibrate eye "$tmp/eye_set" --headset "$headset" --glint-lut "$tmp/pose.json" -o "$tmp/none_eye.json"
expect_error lut_glint_grid 2 'each range must be a whole number of steps' lut glint "$headset" -o "$tmp/none_eye_lut.json" --step-xy-mm 0.7
expect_error capture_eye_alpha 2 'alpha must lie in' capture eye "$headset" -o "$tmp/none_eye_set" --alpha 0
check calibrate_eye_no_output $(( $(ls -d "$tmp"/none_eye* 2>/dev/null | wc -l) != 0 )) "a failed eye step left a file"

# Calibration step 4: the lens IOR.
"$hmdsim" capture ior "$headset" -o "$tmp/ior_set" --wavelength-nm 560 --distances-mm 20,40 \
  --set 'headset.lens.medium={"model":"constant","n":1.515}' --set "$distorted" >/dev/null 2>"$tmp/err"
check capture_ior $? "capture ior failed: $(cat "$tmp/err")"
expect_ok calibrate_ior '"ior": 1\.51[45]' calibrate ior "$tmp/ior_set" --camera "$tmp/camera.json" --lens "$dk1" -o "$tmp/ior.json" --json
expect_error calibrate_ior_not_singlet 2 'gullstrand-legrand.json: the IOR step fits a singlet' calibrate ior "$tmp/ior_set" --camera "$tmp/camera.json" --lens "$gle" -o "$tmp/none_ior.json"
expect_error calibrate_ior_wrong_set 2 'a camera-pose set, not an ior set' calibrate ior "$tmp/pose_set" --camera "$tmp/camera.json" --lens "$dk1" -o "$tmp/none_ior.json"
expect_error calibrate_ior_bounds 2 'need 1 <= min IOR < max IOR' calibrate ior "$tmp/ior_set" --camera "$tmp/camera.json" --lens "$dk1" --min-ior 1.6 --max-ior 1.5 -o "$tmp/none_ior.json"
expect_error capture_ior_distances 2 '--distances-mm: expected positive comma-separated numbers' capture ior "$headset" -o "$tmp/none_ior_set" --distances-mm 20,x
expect_error capture_ior_too_many 2 "--distances-mm: at most 1000 pattern distances" capture ior "$headset" -o "$tmp/none_ior_set" --distances-mm "$(seq -s, 1 1001)"
check calibrate_ior_no_output $(( $(ls -d "$tmp"/none_ior* 2>/dev/null | wc -l) != 0 )) "a failed IOR step left a file"

# Calibration step 3: the lens profile from a point cloud.
"$hmdsim" capture lens-scan "$headset" -o "$tmp/lens.ply" --points 6000 --set 'headset.lens.yaw_deg=1.5' >/dev/null 2>"$tmp/err"
check capture_lens_scan $? "capture lens-scan failed: $(cat "$tmp/err")"
expect_ok calibrate_lens_profile '"eye_side_rms_um": [0-4]\.' calibrate lens-profile "$tmp/lens.ply" -o "$tmp/fitted_lens.json" --truth "$headset" --set 'headset.lens.yaw_deg=1.5' --json
expect_ok fitted_lens_loads '"power_D": 2[23]\.' optics paraxial "$tmp/fitted_lens.json" --wavelength-nm 560 --json
printf '1 2 3\n4 5\n' >"$tmp/bad.xyz"
expect_error lens_profile_bad_xyz 2 'bad.xyz:2: expected three numbers' calibrate lens-profile "$tmp/bad.xyz" -o "$tmp/none_lens.json"
printf '1 2 3\n4 5 6\n7 8 9\n' >"$tmp/few.xyz"
expect_error lens_profile_few 2 '3 points; at least 200 are needed' calibrate lens-profile "$tmp/few.xyz" -o "$tmp/none_lens.json"
expect_error lens_profile_medium 2 'unknown medium "unobtainium"' calibrate lens-profile "$tmp/lens.ply" --medium unobtainium -o "$tmp/none_lens.json"
expect_error lens_scan_points 2 'points must lie within' capture lens-scan "$headset" -o "$tmp/none_lens.ply" --points 5
"$hmdsim" calibrate lens-profile "$tmp/lens.ply" -o "$tmp/fitted_lens.json" --report "$tmp/lens_report.json" >/dev/null 2>"$tmp/err"
check lens_profile_report $? "lens-profile --report failed: $(cat "$tmp/err")"
"$hmdsim" calibrate headset "$headset" -o "$tmp/calibrated.json" --camera "$tmp/camera.json" --camera-pose "$tmp/pose.json" \
  --mirror "$tmp/mirror.json" --lens-profile "$tmp/lens_report.json" --ior "$tmp/ior.json" --lens-holder "$tmp/holder.json" --eye "$tmp/eye.json" >/dev/null 2>"$tmp/err"
check calibrate_headset $? "calibrate headset failed: $(cat "$tmp/err")"
expect_ok calibrated_headset_loads '"semi_axes_px"' labels "$tmp/calibrated.json" --json
expect_error calibrate_headset_wrong_file 2 'pose.json:.*/format: expected "hmdsim.mirror-pose/1"' calibrate headset "$headset" -o "$tmp/none_lens_headset.json" --mirror "$tmp/pose.json"
mkdir -p "$tmp/all/camera" && cp -r "$tmp/cap/." "$tmp/all/camera/" && cp -r "$tmp/pose_set" "$tmp/all/camera-pose" && cp -r "$tmp/mirror_set" "$tmp/all/mirror"
cp "$tmp/lens.ply" "$tmp/all/lens-scan.ply" && cp -r "$tmp/ior_set" "$tmp/all/ior-560" && cp -r "$tmp/holder_set" "$tmp/all/lens-holder" && cp -r "$tmp/eye_set" "$tmp/all/eye"
"$hmdsim" calibrate all "$tmp/all" --nominal "$headset" -o "$tmp/all_out/calibrated.json" --glint-render-spp 0 --json >"$tmp/out" 2>"$tmp/err"
check calibrate_all $? "calibrate all failed: $(cat "$tmp/err")"
/usr/bin/python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["format"] == "hmdsim.calibration-report/1" and d["captures"] == "../all", d["captures"]' "$tmp/out"
check calibrate_all_json $? "calibrate all --json: stdout is not the report with paths relative to it: $(head -c 300 "$tmp/out")"
grep -q '^calibrate all: 1[0-9]/1[0-9] stages' "$tmp/err"; check calibrate_all_progress $? "no progress line off a terminal: $(head -3 "$tmp/err")"
# The calibrated folder moved elsewhere still works: its files name each other relative to themselves.
cp -r "$tmp/all_out" "$tmp/moved_out"
expect_ok calibrated_folder_moves '"samples"' lut build "$tmp/moved_out/calibrated.json" -o "$tmp/moved_out/gaze.lut" --samples 60 --json
check calibrate_all_files $(( $(ls "$tmp"/all_out/{camera,pose,mirror,lens,lens_report,ior-560,lens_holder,optics,glint_lut,eye,calibrated,report}.json 2>/dev/null | wc -l) != 12 )) "calibrate all did not write every step's file"
check calibrate_all_overlays $(( $(ls "$tmp"/all_out/{camera,pose,mirror,ior-560,lens_holder,eye}_overlay/*.png 2>/dev/null | wc -l) < 7 )) "calibrate all did not draw every fit"
expect_error calibrate_all_no_camera 2 'no camera/capture.json' calibrate all "$tmp/cap_overlay" --nominal "$headset" -o "$tmp/none_lens_all.json"
check lens_profile_no_output $(( $(ls "$tmp"/none_lens* 2>/dev/null | wc -l) != 0 )) "a failed lens step left a file"

# hmdsim distortion / eval distortion (docs/distortion.md).
expect_ok distortion_build '"panotools_rms_arcmin"' distortion "$headset" -o "$tmp/dist" --grid 17x17 --gaze-samples 4 --json
check distortion_files $(( $(ls "$tmp"/dist/right/{distortion.json,uv_red.exr,uv_green.exr,uv_blue.exr} 2>/dev/null | wc -l) != 4 )) "distortion did not write the mesh and the three UV maps"
expect_ok distortion_eval '"gaze_blend_cubic"' eval distortion "$tmp/dist/right/distortion.json" --headset "$headset" --points 8x10 --gazes 2 -o "$tmp/dist_eval" --json
check distortion_eval_maps $(( $(ls "$tmp"/dist_eval/{distortion_eval.json,mesh_residual.png,mesh_cubic_residual.png,gaze_residual.png,gaze_cubic_residual.png} 2>/dev/null | wc -l) != 5 )) "eval distortion did not write its file and maps"
# Per user: the correction traced from the user's eye (its seat, cornea, apex distance).
expect_ok distortion_user '"user": ".*user.json"' distortion "$headset" --user "$tmp/user.json" -o "$tmp/dist_user" --grid 17x17 --json
expect_ok distortion_eval_user '"user": ".*user.json"' eval distortion "$tmp/dist_user/right/distortion.json" --headset "$headset" --user "$tmp/user.json" --points 8x10 --json
expect_error distortion_user_side 2 'user.json: /side: the user file is for the right eye, and no headset given models it' distortion "$src/scenes/stengel2015-left.json" --user "$tmp/user.json" -o "$tmp/dist_bad"
expect_error distortion_bad_grid 2 '--grid: expected COLUMNSxROWS' distortion "$headset" -o "$tmp/dist_bad" --grid 65
expect_error distortion_bad_gaze 2 'gaze_samples must be 0 or a square' distortion "$headset" -o "$tmp/dist_bad" --gaze-samples 10
expect_error distortion_bad_wavelengths 2 '--wavelengths-nm: expected three' distortion "$headset" -o "$tmp/dist_bad" --wavelengths-nm 610,540
expect_error distortion_infrared 2 'visible light' distortion "$headset" -o "$tmp/dist_bad" --wavelengths-nm 610,540,850
expect_error distortion_same_side 2 'both headsets model the right eye' distortion "$headset" "$headset" -o "$tmp/dist_bad"
check distortion_no_output $(( $(ls "$tmp"/dist_bad 2>/dev/null | wc -l) != 0 )) "a refused distortion wrote files"
expect_error distortion_eval_wrong_eye 2 'models the left eye' eval distortion "$tmp/dist/right/distortion.json" --headset "$src/scenes/stengel2015-left.json"
echo '{"format": "hmdsim.display-correction/1", "eye": "right"}' >"$tmp/dist_cut.json"
expect_error distortion_eval_damaged 2 'dist_cut.json.*headset_hash' eval distortion "$tmp/dist_cut.json" --headset "$headset"

echo "$passes passed, $failures failed"
[ "$failures" -eq 0 ]
