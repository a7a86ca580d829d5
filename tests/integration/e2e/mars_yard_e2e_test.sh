#!/usr/bin/env bash
# End to end with ground truth: a short simulated Mars-yard drive, rendered by cairn-sim, replayed by
# the demo script through cairn-fsw (fast deterministic replay) -> UDP -> cairn-ground, evaluated by cairn-eval
# and reported by tools/demo/report.py. Fails when the pipeline breaks, when the estimate is not clearly better
# than dead reckoning, when a flight rule is broken (heap use after init, telemetry errors), or when two fast
# replays do not give byte-identical telemetry. Task times and overruns at wall speed are a performance figure,
# measured by `toolchain/run demo` (real-time replay) and not asserted here: on a shared machine they measure the
# machine.
# usage: mars_yard_e2e_test.sh BIN_DIR
set -uo pipefail
BIN="$1"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
WORK="$(mktemp -d "${TMPDIR:-/tmp}/cairn-e2e.XXXXXX")"
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$BIN/cairn-sim" rover --out "$WORK/rec" --seed 7 --duration 45 2>"$WORK/sim.err" || { cat "$WORK/sim.err"; fail "cairn-sim rover"; }
CAIRN_DEMO_RECORDING="$WORK/rec" CAIRN_DEMO_FAST=1 CAIRN_DEMO_OUT="$WORK/out" CAIRN_DEMO_BIN="$BIN" \
  bash "$ROOT/tools/demo/demo.sh" >"$WORK/demo.log" 2>&1 || { tail -40 "$WORK/demo.log"; fail "the demo script"; }
sed -n '/\[demo 4\]/,$p' "$WORK/demo.log"
grep -E '^cairn-fsw: (done|estimator):' "$WORK/out/slam.fsw.err"

/usr/bin/python3 - "$WORK/out/summary.json" <<'PY' || fail "targets of the short drive"
import json, sys
s = json.load(open(sys.argv[1]))
problems = []
def need(ok, what):
    if not ok:
        problems.append(what)
need(s["distance_m"] > 20, f"distance {s['distance_m']:.1f} m: the drive did not happen")
need(s["ate_rmse_m"] < 0.25, f"ATE {s['ate_rmse_m']:.3f} m >= 0.25 m")
need(s["ate_rmse_m"] * 1.25 < s["dr_ate_rmse_m"], f"ATE {s['ate_rmse_m']:.3f} m is not 1.25x better than dead reckoning {s['dr_ate_rmse_m']:.3f} m")
need(s["heap_allocs_after_init"] == 0, f"heap allocations after init {s['heap_allocs_after_init']}")
need(s["crc_errors"] == 0 and s["sequence_gaps"] == 0, f"telemetry CRC errors {s['crc_errors']}, gaps {s['sequence_gaps']}")
need((s["landmarks_xyz"] or 0) + (s["landmarks_rigid_body"] or 0) > 0, "no converged landmark in the map")
print("e2e summary:", json.dumps(s))
if problems:
    print("\n".join(problems), file=sys.stderr)
    sys.exit(1)
PY

# Determinism: two fast replays of the same recording give the same datagrams, byte for byte.
fast_replay() {  # fast_replay NAME: cairn-fsw in fast mode into a cairn-ground that keeps every datagram
  "$BIN/cairn-ground" --listen 127.0.0.1:0 --raw "$WORK/$1.raw" 2>"$WORK/$1.ground.err" >/dev/null &
  local ground=$! port=""
  for _ in $(seq 1 100); do
    port=$(sed -n 's/.*listening on 127\.0\.0\.1:\([0-9]*\).*/\1/p' "$WORK/$1.ground.err" | head -1)
    [ -n "$port" ] && break
    sleep 0.05
  done
  [ -n "$port" ] || fail "cairn-ground did not start"
  "$BIN/cairn-fsw" --config "$ROOT/config/rover.yaml" --replay "$WORK/rec" --telemetry "127.0.0.1:$port" \
    2>"$WORK/$1.fsw.err" || { cat "$WORK/$1.fsw.err"; fail "fast replay $1"; }
  sleep 0.3
  kill -INT "$ground"
  wait "$ground" 2>/dev/null
}
fast_replay first
fast_replay second
[ -s "$WORK/first.raw" ] || fail "no telemetry received in the fast replay"
cmp "$WORK/first.raw" "$WORK/second.raw" || fail "two fast replays gave different telemetry"
echo "determinism: $(stat -c %s "$WORK/first.raw") bytes of telemetry identical in two fast replays"
echo "PASS"
