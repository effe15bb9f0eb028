#!/usr/bin/env bash
# The end-to-end demo on simulated wearers: per wearer 15 mocap-sensord daemons (simulated boards
# with drawn errors, standing in the reference pose) and a simulated mocap-positiond receiver (ann:
# DGPS, bob: RTK) walking a circle; mocap-fusiond turns them into positioned postures; lcm-logger
# records everything; mocap-render draws it (MP4 + PNGs) and mocap-export writes the postures as CSV.
# Multicast stays inside a private network namespace (it re-executes itself under `unshare -n`;
# needs root, as scripts/setup.sh has).
#   scripts/demo.sh [OUT_DIR] [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out}
SECS=${2:-15}
B=build/bin
if [ -z "${MOCAP_DEMO_IN_NETNS:-}" ]; then
  exec env MOCAP_DEMO_IN_NETNS=1 unshare -n sh -c "ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec bash '$0' '$OUT' '$SECS'"
fi
mkdir -p "$OUT"
URL="udpm://239.255.76.67:7667?ttl=0"
LOG="$OUT/demo.lcmlog"
rm -f "$LOG"
SEGMENTS="pelvis chest head l_upper_arm l_forearm l_hand r_upper_arm r_forearm r_hand l_thigh l_shank l_foot r_thigh r_shank r_foot"
echo "== demo: 2 simulated wearers x 15 sensors + positioning + fusion for ${SECS} s (private network namespace)"
lcm-logger --lcm-url="$URL" "$LOG" >/dev/null 2>&1 &
LOGGER=$!
PIDS=()
seed=1
for w in ann bob; do
  for s in $SEGMENTS; do
    $B/mocap-sensord --lcm-url "$URL" --wearer $w --segment $s --set sim.motion=static --set sim.seed=$seed \
      --duration "$SECS" --log-level warn &
    PIDS+=($!)
    seed=$((seed + 1))
  done
done
$B/mocap-fusiond --lcm-url "$URL" --duration "$SECS" --capture-after 2 2>"$OUT/fusiond.log" &
PIDS+=($!)
$B/mocap-positiond --lcm-url "$URL" --wearer ann --source sim --set sim.profile=dgps --set antenna.segment=pelvis \
  --set "sim.centre=0 5 0" --set sim.radius=5 --origin "52.0 4.37 0" --duration "$SECS" 2>"$OUT/positiond_ann.log" &
PIDS+=($!)
$B/mocap-positiond --lcm-url "$URL" --wearer bob --source sim --set sim.profile=rtk --set antenna.segment=pelvis \
  --set "sim.centre=3 0 0" --set sim.radius=3 --set sim.seed=2 --origin "52.0 4.37 0" --duration "$SECS" \
  2>"$OUT/positiond_bob.log" &
PIDS+=($!)
for ((i = 1; i <= SECS; i++)); do
  sleep 1
  printf '\r   running: %d/%d s' "$i" "$SECS"
done
echo
for p in "${PIDS[@]}"; do wait "$p"; done
sleep 0.3
kill "$LOGGER"
wait "$LOGGER" 2>/dev/null || true
tail -1 "$OUT/fusiond.log"
echo "== rendering $LOG"
$B/mocap-render -i "$LOG" --mp4 "$OUT/demo.mp4" --png "$OUT/demo.png" --png-at $((SECS - 3))
$B/mocap-render -i "$LOG" --png "$OUT/demo_map.png" --view map
$B/mocap-export -i "$LOG" --csv "$OUT/demo_postures.csv" --bvh "$OUT/demo_ann.bvh" --wearer ann
echo "== wrote $OUT/demo.mp4, $OUT/demo.png, $OUT/demo_map.png, $OUT/demo_postures.csv, $OUT/demo_ann.bvh"
