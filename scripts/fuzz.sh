#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/: clang, ASan + UBSan, docs/reliability.md) in build-fuzz/ and
# runs each for SECONDS (default 60) from its committed seeds (fuzz/corpus/TARGET/); the inputs it
# finds are kept in build-fuzz/fuzz/corpus/TARGET/ for the next run. The first finding (a crash, a
# sanitizer report, a leak, a timeout of 10 s, a single allocation over 1 GiB or a resident size
# over 2.5 GiB, ASan's own overhead included) stops the script with a non-zero exit; its input is
# saved as build-fuzz/fuzz/findings/TARGET/crash-… (or leak-, timeout-, oom-) and the log shown.
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]   (the targets: fuzz/CMakeLists.txt; default all)
# FUZZ_RUNS=N stops each target after N executions instead (SECONDS still bounds it). Runs of
# different targets may go side by side, one process each.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
shift || true
case "$seconds" in ''|*[!0-9]*) echo "fuzz.sh: SECONDS must be a whole number, got '$seconds'" >&2; exit 2;; esac
runs="${FUZZ_RUNS:--1}"
case "$runs" in -1) ;; ''|*[!0-9]*) echo "fuzz.sh: FUZZ_RUNS must be a whole number, got '$runs'" >&2; exit 2;; esac
if [ ! -f build-fuzz/build.ninja ]; then
  CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHMDSIM_BUILD_FUZZ=ON \
    -DHMDSIM_BUILD_TESTS=OFF -DHMDSIM_BUILD_BENCH=OFF -DHMDSIM_BUILD_PYTHON=OFF >/dev/null
fi
# One build at a time: runs started side by side would otherwise race on the same archives.
flock build-fuzz/.build.lock cmake --build build-fuzz --target fuzz_targets --parallel "$(nproc)"
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=($(ls fuzz/corpus))
export LSAN_OPTIONS="suppressions=$(pwd)/fuzz/lsan.supp:print_suppressions=0"
printf '%-12s %12s %8s %8s  %s\n' target executions exec/s coverage result
for t in "${targets[@]}"; do
  exe="build-fuzz/fuzz/fuzz_$t"
  [ -x "$exe" ] || { echo "fuzz.sh: no fuzz target '$t' (the targets: $(ls fuzz/corpus | tr '\n' ' '))" >&2; exit 2; }
  work="build-fuzz/fuzz/corpus/$t" findings="build-fuzz/fuzz/findings/$t" log="build-fuzz/fuzz/logs/$t.log"
  # The sanitizers' reports go to files: while hmdsim reads a PNG, stderr is captured (libpng's own
  # messages are dropped), and a report written then would be lost with it.
  sanitizer_log="$(pwd)/build-fuzz/fuzz/logs/$t.sanitizer"
  mkdir -p "$work" "$findings" "$(dirname "$log")"
  rm -f "$sanitizer_log".*
  export ASAN_OPTIONS="detect_leaks=1:quarantine_size_mb=64:allocator_may_return_null=0:log_path=$sanitizer_log"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:log_path=$sanitizer_log"
  status=0
  "$exe" "$work" "fuzz/corpus/$t" -max_total_time="$seconds" -runs="$runs" -timeout=10 -malloc_limit_mb=1024 -rss_limit_mb=2560 \
    -print_final_stats=1 -artifact_prefix="$findings/" >"$log" 2>&1 || status=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  if [ "$status" -ne 0 ]; then
    printf '%-12s %12s %8s %8s  %s\n' "$t" "${execs:-?}" "${rate:-?}" "${cov:-?}" "FINDING (exit $status): $log"
    tail -60 "$log" >&2
    cat "$sanitizer_log".* 2>/dev/null | head -80 >&2
    echo "reproduce: $exe $findings/<file>" >&2
    exit 1
  fi
  printf '%-12s %12s %8s %8s  %s\n' "$t" "$execs" "$rate" "$cov" "0 findings"
done
