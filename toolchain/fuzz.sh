#!/usr/bin/env bash
# toolchain/fuzz.sh [SECONDS]: builds the libFuzzer targets (CMake preset `fuzz`, clang-14, ASan+UBSan, in
# build/fuzz) and runs each for SECONDS (default 60) on a scratch copy of its seed corpus tests/fuzz/corpus/<name>/
# (the repository's corpus is never written). Prints one line per target and exits non-zero when any target
# crashed, leaked, timed out or could not run; the crashing inputs are kept and their paths printed.
# Environment: CAIRN_FUZZ_TARGETS="candump dbc" runs only those; CAIRN_FUZZ_WORK=DIR keeps the scratch tree there;
# CAIRN_BUILD_JOBS (default 2) is both the build parallelism and how many targets fuzz at once.
set -euo pipefail

seconds="${1:-60}"
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "usage: toolchain/fuzz.sh [SECONDS]  (a positive whole number, default 60)" >&2
  exit 2
fi

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build/fuzz"
corpus_root="$root/tests/fuzz/corpus"
jobs="${CAIRN_BUILD_JOBS:-2}"

cd "$root"
cmake --preset fuzz > "${TMPDIR:-/tmp}/cairn-fuzz-configure.log" 2>&1 || {
  cat "${TMPDIR:-/tmp}/cairn-fuzz-configure.log" >&2
  echo "fuzz: configuring the fuzz preset failed" >&2
  exit 1
}
cmake --build "$build" --target cairn-fuzz-all -j "$jobs"

if [ -n "${CAIRN_FUZZ_TARGETS:-}" ]; then
  read -r -a targets <<< "$CAIRN_FUZZ_TARGETS"
else
  targets=()
  for exe in "$build"/bin/cairn-fuzz-*; do
    [ -x "$exe" ] && targets+=("${exe##*/cairn-fuzz-}")
  done
fi
if [ "${#targets[@]}" -eq 0 ]; then
  echo "fuzz: no fuzz targets were built" >&2
  exit 1
fi

if [ -n "${CAIRN_FUZZ_WORK:-}" ]; then
  work="$CAIRN_FUZZ_WORK"
  mkdir -p "$work"
else
  work="$(mktemp -d "${TMPDIR:-/tmp}/cairn-fuzz.XXXXXX")"
fi

# One target: fuzz for $seconds on a scratch corpus, then write its report line to $work/$name/result.
run_target() {
  local name="$1" exe="$build/bin/cairn-fuzz-$1"
  local scratch="$work/$name/corpus" artifacts="$work/$name/artifacts/" log="$work/$name/fuzz.log"
  rm -rf "$work/$name"
  mkdir -p "$scratch" "$artifacts"
  if [ ! -x "$exe" ]; then
    printf '%-14s %s\n' "$name" "MISSING: $exe was not built" > "$work/$name/result"
    return
  fi
  if [ -d "$corpus_root/$name" ]; then
    cp -R "$corpus_root/$name/." "$scratch/"
  fi
  local rc=0
  "$exe" "$scratch" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=25 -print_final_stats=1 \
    -artifact_prefix="$artifacts" > "$log" 2>&1 || rc=$?
  local runs speed cov ft files crashes result
  runs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
  speed="$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)"
  cov="$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2 || true)"
  ft="$(grep -o 'ft: [0-9]*' "$log" | tail -1 | cut -d' ' -f2 || true)"
  files="$(find "$scratch" -type f | wc -l)"
  crashes="$(find "$artifacts" -type f | wc -l)"
  if [ "$rc" -eq 0 ] && [ "$crashes" -eq 0 ]; then
    result="ok, crashes 0"
  else
    result="FAILED (exit $rc), crashes $crashes: $(find "$artifacts" -type f | tr '\n' ' ')log $log"
  fi
  printf '%-14s %10s %9s %8s %8s %8s  %s\n' "$name" "${runs:-?}" "${speed:-?}" "${cov:-?}" "${ft:-?}" "$files" \
    "$result" > "$work/$name/result"
}

# Targets run $jobs at a time (each is single-threaded); the report lines come out in target order.
echo "fuzz: ${#targets[@]} targets, $seconds s each, $jobs at a time"
running=0
for name in "${targets[@]}"; do
  run_target "$name" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait
failed=0
passed=0
printf '%-14s %10s %9s %8s %8s %8s  %s\n' target runs exec/s cov ft corpus result
for name in "${targets[@]}"; do
  cat "$work/$name/result"
  if grep -q ' ok, crashes 0$' "$work/$name/result"; then passed=$((passed + 1)); else failed=1; fi
done
echo "fuzz: $passed of ${#targets[@]} targets ran $seconds s without a crash"

if [ "$failed" -ne 0 ]; then
  echo "fuzz: at least one target failed; inputs and logs are under $work" >&2
  exit 1
fi
[ -z "${CAIRN_FUZZ_WORK:-}" ] && rm -rf "$work"
exit 0
