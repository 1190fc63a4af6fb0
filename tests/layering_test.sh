#!/usr/bin/env bash
# The module layering (README "Layout"): each library includes only its own headers and those of
# the layers below it; no upward include. core → {optics, gaze_lut} → {sim, tracking} → calib → workflow → apps
# (tracking: core and optics only, never sim, so that a real tracker links it without the renderer).
#   layering_test.sh SOURCE_DIR
set -uo pipefail
src=${1:?usage: layering_test.sh SOURCE_DIR}
failures=0
# allowed DIR MODULE...: files under DIR may include hmd/<MODULE>/ headers of these modules only.
allowed() {
  local dir=$1; shift
  local pattern
  pattern=$(printf '%s|' "$@"); pattern=${pattern%|}
  while IFS= read -r line; do
    echo "FAIL: upward include: $line"
    failures=$((failures + 1))
  done < <(grep -rnE '#include "hmd/[a-z_]+/' "$src/$dir" --include='*.hpp' --include='*.cpp' |
           grep -vE "#include \"hmd/($pattern)/")
}
allowed core core
allowed optics core optics
allowed gaze_lut core gaze_lut
allowed sim core optics sim
allowed tracking core optics tracking
allowed calib core optics gaze_lut sim tracking calib
allowed workflow core optics gaze_lut sim tracking calib workflow
if [ "$failures" -gt 0 ]; then echo "$failures upward includes"; exit 1; fi
echo "layering: no upward include"
