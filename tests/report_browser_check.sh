#!/usr/bin/env bash
# Opens a report page in a real browser (Debian's chromium, headless) and checks that it renders:
# the page's own load-time check (core::HtmlPage: every image decoded, no script error) says "ok",
# the browser logged no console error, and a screenshot was taken. Usage: report_browser_check.sh PAGE.html
set -euo pipefail
page=$(realpath "$1")
browser=$(command -v chromium || command -v chromium-browser || true)
[ -n "$browser" ] || { echo "FAIL: no chromium (scripts/install-deps.sh installs it)"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# --no-sandbox: CI runs as root, where Chromium's sandbox refuses to start.
flags=(--headless --no-sandbox --disable-gpu --hide-scrollbars --user-data-dir="$tmp/profile"
       --virtual-time-budget=10000 --enable-logging=stderr --v=0)
timeout 120 "$browser" "${flags[@]}" --dump-dom "file://$page" >"$tmp/dom.html" 2>"$tmp/log" || {
  tail -5 "$tmp/log"; echo "FAIL: chromium could not open $page"; exit 1; }
check=$(grep -o 'data-self-check="[^"]*"' "$tmp/dom.html" || true)
[ "$check" = 'data-self-check="ok"' ] || { echo "FAIL: the page's check: ${check:-none (its script did not run)}"; exit 1; }
if grep -E 'CONSOLE|Uncaught' "$tmp/log" | grep -v 'data-self-check' >"$tmp/console"; then
  cat "$tmp/console"; echo "FAIL: console messages"; exit 1
fi
timeout 120 "$browser" "${flags[@]}" --window-size=1400,2000 --screenshot="$tmp/shot.png" "file://$page" \
  >/dev/null 2>&1 || { echo "FAIL: no screenshot"; exit 1; }
[ "$(stat -c %s "$tmp/shot.png")" -gt 10000 ] || { echo "FAIL: the screenshot is (nearly) empty"; exit 1; }
images=$(grep -o '<img class="zoom"' "$tmp/dom.html" | wc -l)
figures=$(grep -o '<figure class="plot"><svg' "$tmp/dom.html" | wc -l)
echo "report renders in chromium: $images images decoded, $figures plots, no console error"
