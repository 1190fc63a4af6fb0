#!/usr/bin/env bash
# Tracks a folder of real eye-camera frames and scores the result against its ground truth
# (docs/tracking.md, "Real frames"). Nothing here is committed data: the frames stay where they are.
#
#   scripts/real-frames.sh DIR [-o OUT] [--hmdsim PATH] [-- TRACK-FLAGS...]
#
# DIR is either a folder with gt.csv (image_path,cx,cy,major,minor,angle_deg[,state]) or a TEyeD
# checkout: DIR/processed/<recording>/image/NNNNNNN.png with
# DIR/sample_data/annotations/<recording>.mp4pupil_eli.txt (FRAME;ANGLE;CENTER X;CENTER Y;WIDTH;HEIGHT,
# -1 for no pupil) and, when present, <recording>.mp4eye_movements.txt (2 = blink). For TEyeD, each
# recording's gt.csv is written beside its image folder: WIDTH and HEIGHT are full axes and the one
# along ANGLE is WIDTH (the ellipse is OpenCV's fit of the eight landmarks), frames with a pupil in a
# blink are partially_occluded, the others visible, and frames without one closed.
# For each gt.csv: hmdsim track on its frames, alone and as a --sequence, then hmdsim eval pupil --gt;
# results and reports go to OUT (default DIR/hmdsim-eval/<name>). A frame that cannot be read (a
# truncated PNG) is left out, and said so.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
hmdsim="$here/../build/hmdsim"
dir="" out="" track_flags=()
while [ $# -gt 0 ]; do
  case "$1" in
    -o) out="$2"; shift 2 ;;
    --hmdsim) hmdsim="$2"; shift 2 ;;
    --) shift; track_flags=("$@"); break ;;
    -*) echo "real-frames.sh: unknown flag $1" >&2; exit 2 ;;
    *) [ -z "$dir" ] || { echo "real-frames.sh: one DIR only" >&2; exit 2; }; dir="$1"; shift ;;
  esac
done
[ -n "$dir" ] || { echo "usage: real-frames.sh DIR [-o OUT] [--hmdsim PATH] [-- TRACK-FLAGS...]" >&2; exit 2; }
[ -d "$dir" ] || { echo "real-frames.sh: $dir: not a directory" >&2; exit 2; }
[ -x "$hmdsim" ] || { echo "real-frames.sh: $hmdsim: not built (bash scripts/build.sh)" >&2; exit 2; }
dir=$(cd "$dir" && pwd)

# TEyeD: one gt.csv per recording.
tables=()
if [ -f "$dir/gt.csv" ]; then
  tables+=("$dir/gt.csv")
elif [ -d "$dir/processed" ] && [ -d "$dir/sample_data/annotations" ]; then
  for rec_dir in "$dir"/processed/*/; do
    rec=$(basename "$rec_dir")
    ann="$dir/sample_data/annotations/$rec.mp4pupil_eli.txt"
    [ -f "$ann" ] && [ -d "$rec_dir/image" ] || continue
    moves="$dir/sample_data/annotations/$rec.mp4eye_movements.txt"
    [ -f "$moves" ] || moves=/dev/null
    awk -F';' -v dir="$rec_dir" '
      NR == FNR { if ($1 ~ /^[0-9]+$/) blink[$1 + 0] = ($2 == 2); next }
      FNR == 1 { print "image_path,cx,cy,major,minor,angle_deg,state"; next }
      $1 ~ /^[0-9]+$/ {
        image = sprintf("image/%07d.png", $1)
        if ((getline line < (dir image)) < 0) next   # no such frame
        close(dir image)
        if ($3 + 0 < 0) { print image ",,,,,,closed"; next }
        a = $2 + 0; w = $5 + 0; h = $6 + 0
        if (w >= h) { major = w; minor = h } else { major = h; minor = w; a += 90 }
        a = a - 180 * int(a / 180); if (a < 0) a += 180
        printf "%s,%s,%s,%s,%s,%.4f,%s\n", image, $3, $4, major, minor, a, blink[$1 + 0] ? "partially_occluded" : "visible"
      }' "$moves" "$ann" >"$rec_dir/gt.csv.tmp"
    mv "$rec_dir/gt.csv.tmp" "$rec_dir/gt.csv"
    tables+=("$rec_dir/gt.csv")
  done
fi
[ ${#tables[@]} -gt 0 ] || { echo "real-frames.sh: $dir has no gt.csv and no TEyeD recording" >&2; exit 2; }

for table in "${tables[@]}"; do
  base=$(dirname "$table")
  name=$(basename "$base")
  dest="${out:-$dir/hmdsim-eval}/$name"
  mkdir -p "$dest"
  (cd "$base" && tail -n +2 gt.csv | cut -d, -f1) >"$dest/frames.txt"
  for mode in single sequence; do
    extra=()
    [ $mode = sequence ] && extra=(--sequence)
    # A frame that cannot be read stops the run naming it: leave it out and run again.
    for attempt in $(seq 1 50); do
      if (cd "$base" && "$hmdsim" track --list "$dest/frames.txt" "${extra[@]}" "${track_flags[@]}" \
            -o "$dest/$mode.jsonl" 2>"$dest/track.err"); then
        break
      fi
      # The error names the file first ("FILE: a damaged PNG: …", "FILE: cannot read the image …").
      bad=$(sed -n 's/^hmdsim: error: \([^:]*\): .*/\1/p' "$dest/track.err" | head -1)
      [ -n "$bad" ] && grep -qxF "$bad" "$dest/frames.txt" || { cat "$dest/track.err" >&2; exit 1; }
      echo "real-frames.sh: $base/$bad cannot be read; left out" >&2
      grep -vxF "$bad" "$dest/frames.txt" >"$dest/frames.tmp" && mv "$dest/frames.tmp" "$dest/frames.txt"
    done
    (cd "$base" && "$hmdsim" eval pupil --results "$dest/$mode.jsonl" --gt gt.csv) >"$dest/$mode.txt"
    (cd "$base" && "$hmdsim" eval pupil --results "$dest/$mode.jsonl" --gt gt.csv --json) >"$dest/$mode.json"
    echo "== $name ($mode): $(wc -l <"$dest/frames.txt") frames; $dest/$mode.txt"
    cat "$dest/$mode.txt"
  done
done
