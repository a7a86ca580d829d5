#!/usr/bin/env bash
# toolchain/run demo: the main job. A simulated rover drives through a Mars-yard scene; its recorded CAN traffic
# and camera frames replay through cairn-fsw (the flight program: HAL replay drivers, cyclic executive in
# real time, EKF-SLAM), poses go out over UDP as CCSDS packets, cairn-ground records them, and cairn-eval says how
# good they were against the simulator's ground truth and against dead reckoning on the same drive.
#
# Environment (the end-to-end test uses these; a user needs none of them):
#   CAIRN_DEMO_RECORDING=DIR   replay this recording (with its groundtruth.tum) instead of rendering one
#   CAIRN_DEMO_FAST=1          replay in the fast deterministic mode instead of real time
#   CAIRN_DEMO_SIM_ARGS="..."  extra cairn-sim rover arguments (e.g. "--duration 40 --seed 5")
#   CAIRN_DEMO_SIM_DIR=DIR     where the rendered recording is cached (default build/sim/default)
#   CAIRN_DEMO_OUT=DIR         where the report goes (default build/demo)
#   CAIRN_DEMO_BIN=DIR         the binaries (default build/host/bin)
# Options: --serve [ADDR:PORT]  serve the Open MCT ground station during the run and after it, until Ctrl-C
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BIN="${CAIRN_DEMO_BIN:-$ROOT/build/host/bin}"
OUT="${CAIRN_DEMO_OUT:-$ROOT/build/demo}"
CONFIG="$ROOT/config/rover.yaml"
REC="${CAIRN_DEMO_RECORDING:-${CAIRN_DEMO_SIM_DIR:-$ROOT/build/sim/default}}"
mkdir -p "$OUT"
cd "$ROOT" || exit 1

step=0
demo_start=$(date +%s)
section() {
  step=$((step + 1))
  printf '\n\033[1m[demo %d] %s\033[0m  (%d s)\n' "$step" "$*" "$(( $(date +%s) - demo_start ))"
}
die() { printf 'demo: %s\n' "$*" >&2; exit 1; }
# --serve [ADDR:PORT]: the main run's cairn-ground also serves the Open MCT station (default 127.0.0.1:8080), and
# keeps serving what it recorded after the run, until Ctrl-C.
SERVE=""
while [ "$#" -gt 0 ]; do
  case "$1" in
    --serve)
      SERVE="127.0.0.1:8080"
      if [ "$#" -gt 1 ] && [[ "$2" == *:* ]]; then SERVE="$2"; shift; fi ;;
    *) die "unknown argument '$1' (usage: toolchain/run demo [--serve [ADDR:PORT]])" ;;
  esac
  shift
done
STATION_PID="" STATION_URL=""
trap '[ -n "$STATION_PID" ] && kill -INT "$STATION_PID" 2>/dev/null' EXIT
for tool in cairn-sim cairn-fsw cairn-ground cairn-eval; do
  [ -x "$BIN/$tool" ] || die "$BIN/$tool was not built (toolchain/run demo builds it; see the build output above)"
done

# ---- 1. the recording (cached: regenerated only when the simulator's sources or the route changed) ----------
section "Recording: a simulated rover drive through a Mars-yard scene (cairn-sim rover)"
# shellcheck disable=SC2206  # CAIRN_DEMO_SIM_ARGS is a list of words on purpose
sim_args=(rover --out "$REC" --seed 1 ${CAIRN_DEMO_SIM_ARGS:-})
stamp_of() {  # what the default recording depends on
  { printf '%s\n' "${sim_args[*]}"; cat tools/sim/src/*.cpp tools/sim/include/cairn/sim/*.hpp config/sim/* \
      config/rover.dbc 2>/dev/null; } | sha256sum | cut -d' ' -f1
}
if [ -n "${CAIRN_DEMO_RECORDING:-}" ]; then
  [ -d "$REC" ] || die "CAIRN_DEMO_RECORDING=$REC is not a directory"
  echo "  using $REC"
elif [ -f "$REC/.demo-stamp" ] && [ "$(cat "$REC/.demo-stamp")" = "$(stamp_of)" ]; then
  echo "  cached: ${REC#"$ROOT"/} (delete it to render again)"
else
  rm -rf "$REC"
  start=$(date +%s)
  "$BIN/cairn-sim" "${sim_args[@]}" || die "cairn-sim rover failed"
  stamp_of >"$REC/.demo-stamp"
  echo "  rendered in $(( $(date +%s) - start )) s"
fi
[ -f "$REC/groundtruth.tum" ] || die "$REC has no groundtruth.tum"

# ---- 2. the flight software on the recording, poses over UDP to the ground tool ------------------------------
# run_fsw NAME [cairn-fsw options...]: cairn-ground on a free loopback port, cairn-fsw replaying into it.
run_fsw() {
  local name="$1"; shift
  local port_file="$OUT/$name.ground.err"
  rm -f "$OUT/$name.tum" "$OUT/$name.health.csv" "$OUT/$name.ground.json" "$OUT/$name.raw" "$OUT/$name.ground.out"
  # Appended, not truncated: when the demo's own output goes to a file, /dev/stdout is that file.
  local ground_out=/dev/stdout
  [ -n "${GROUND_PROGRESS:-}" ] || ground_out="$OUT/$name.ground.out"
  # cairn-ground runs on the flight CPU (realtime.cpu), where the SCHED_FIFO executive preempts it: on a VM, a
  # datagram that wakes a receiver on another, idle vCPU stalls the sender for 1-3 ms, which the executive counts
  # as telemetry and health overruns (tools/demo/README.md, "Overruns"). On the rover the ground is another machine.
  local serve=()
  [ -n "$SERVE" ] && [ "$name" = slam ] && serve=(--serve "$SERVE" --keep-serving)
  $GROUND_PIN "$BIN/cairn-ground" --listen 127.0.0.1:0 --tum "$OUT/$name.tum" --csv "$OUT/$name.health.csv" \
    --summary "$OUT/$name.ground.json" --raw "$OUT/$name.raw" "${serve[@]}" ${GROUND_PROGRESS:-} \
    2>"$port_file" >>"$ground_out" &
  local ground=$! port="" i
  for i in $(seq 1 100); do
    port=$(sed -n 's/.*listening on 127\.0\.0\.1:\([0-9]*\).*/\1/p' "$port_file" | head -1)
    [ -n "$port" ] && { [ "${#serve[@]}" -eq 0 ] || grep -q "serving http" "$port_file"; } && break
    sleep 0.05
  done
  [ -n "$port" ] || { kill "$ground" 2>/dev/null; cat "$port_file" >&2; die "cairn-ground did not start"; }
  if [ "${#serve[@]}" -gt 0 ]; then
    STATION_URL=$(sed -n 's/.*serving \(http[^ ]*\).*/\1/p' "$port_file" | head -1)
    [ -n "$STATION_URL" ] || { kill "$ground" 2>/dev/null; cat "$port_file" >&2; die "the ground station did not start"; }
    STATION_PID=$ground
    echo "  ground station (Open MCT): $STATION_URL"
  fi
  local rc=0
  if [ -n "${GROUND_PROGRESS:-}" ]; then  # the main run shows its progress; the baseline runs quietly
    "$BIN/cairn-fsw" --config "$CONFIG" --replay "$REC" --telemetry "127.0.0.1:$port" "$@" \
      2> >(tee "$OUT/$name.fsw.err" >&2) || rc=$?
  else
    "$BIN/cairn-fsw" --config "$CONFIG" --replay "$REC" --telemetry "127.0.0.1:$port" "$@" \
      2>"$OUT/$name.fsw.err" || rc=$?
  fi
  sleep 0.3  # the last datagrams in flight
  kill -INT "$ground" 2>/dev/null
  if [ "${#serve[@]}" -gt 0 ]; then  # it writes its outputs and goes on serving the page
    for i in $(seq 1 200); do grep -q "still serving" "$port_file" && break; sleep 0.05; done
    grep -q "still serving" "$port_file" || die "cairn-ground did not write its outputs; see $port_file"
  else
    wait "$ground" 2>/dev/null
  fi
  [ "$rc" -eq 0 ] || die "cairn-fsw ($name) exited with $rc; see $OUT/$name.fsw.err"
  [ -s "$OUT/$name.tum" ] || die "cairn-ground received no pose ($name); see $port_file"
}

FLIGHT_CPU=$(sed -n '/^realtime:/,/^[a-z]/s/^  cpu: *\(-\{0,1\}[0-9]*\).*/\1/p' "$CONFIG" | head -1)
GROUND_PIN=""
if [ -n "$FLIGHT_CPU" ] && [ "$FLIGHT_CPU" -ge 0 ] && [ "$FLIGHT_CPU" -lt "$(nproc)" ] && command -v taskset >/dev/null; then
  GROUND_PIN="taskset -c $FLIGHT_CPU"
fi
mode=(--realtime)
[ "${CAIRN_DEMO_FAST:-0}" = 1 ] && mode=()
# The dead-reckoning baseline runs after the main run: in fast mode with vision off it takes about a second, so
# running it beside the real-time run would save nothing and could only disturb the executive's timing.
section "cairn-fsw: replay through the HAL and the executive ${mode[*]:-(fast mode)}, poses over UDP to cairn-ground"
run_start=$(date +%s)
GROUND_PROGRESS=--progress run_fsw slam "${mode[@]}" --map-out "$OUT/map.csv"
echo "  main run: $(( $(date +%s) - run_start )) s"

section "Baseline: the same drive, dead reckoning only (wheels + gyro, vision off; fast mode)"
run_start=$(date +%s)
GROUND_PROGRESS="" run_fsw dr --dead-reckoning
echo "  baseline run: $(( $(date +%s) - run_start )) s"
echo "  $(grep -m1 "cairn-fsw: done:" "$OUT/dr.fsw.err")"

# ---- 3. evaluation and report ---------------------------------------------------------------------------------
section "Evaluation against ground truth (cairn-eval, SE(3) alignment)"
gt="$REC/groundtruth.tum"
"$BIN/cairn-eval" --gt "$gt" --est "$OUT/slam.tum" --align se3 --json >"$OUT/slam.eval.json" \
  || die "cairn-eval failed on the estimate"
"$BIN/cairn-eval" --gt "$gt" --est "$OUT/dr.tum" --align se3 --json >"$OUT/dr.eval.json" \
  || die "cairn-eval failed on dead reckoning"
/usr/bin/python3 "$ROOT/tools/demo/report.py" --out "$OUT" --recording "$REC" \
  --slam-eval "$OUT/slam.eval.json" --dr-eval "$OUT/dr.eval.json" --ground "$OUT/slam.ground.json" \
  --slam-tum "$OUT/slam.tum" --dr-tum "$OUT/dr.tum" --map "$OUT/map.csv" --fsw-log "$OUT/slam.fsw.err" \
  ${STATION_URL:+--station-url "$STATION_URL"} || die "the report failed"
printf '\n[demo] report: %s, %s, %s\n' "${OUT#"$ROOT"/}/report.md" "${OUT#"$ROOT"/}/trajectory.png" \
  "${OUT#"$ROOT"/}/summary.json"
printf '[demo] done in %d s\n' "$(( $(date +%s) - demo_start ))"
if [ -n "$STATION_PID" ]; then
  printf '[demo] ground station: %s (the run stays on the page; Ctrl-C ends)\n' "$STATION_URL"
  trap 'kill -INT "$STATION_PID" 2>/dev/null; wait "$STATION_PID" 2>/dev/null; STATION_PID=""; exit 0' INT TERM
  wait "$STATION_PID"
  STATION_PID=""
fi
