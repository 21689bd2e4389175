#!/usr/bin/env bash
# A fleet at real time under load: `p3d sim --robots N` (one port each) or `--factory` with N
# clients, driven by the load generator (handshake, motors on, VEL/RVEL every 500 ms, every
# SIP read) for S seconds after a 5 s warm-up. Reports the simulator's CPU from
# /proc/PID/stat (utime + stime, and each: on loopback the kernel's side of TCP, the
# receiving end's included, runs in the sender's system time) over the S seconds, its peak
# and final RSS, and the SIPs each client received per second. Exits non-zero if no client
# got any SIP (a run that measured nothing). Loopback only.
# Usage: sim/examples/fleet_load.sh [N=1000] [S=60] [MODE=robots|factory] [MAP=warehouse]
set -euo pipefail
N=${1:-1000}
S=${2:-60}
MODE=${3:-robots}
MAP=${4:-warehouse}
case $N in ''|*[!0-9]*|0) echo "N (robots) is a whole number from 1, not '$N'" >&2; exit 2 ;; esac
case $S in ''|*[!0-9]*|0) echo "S (seconds) is a whole number from 1, not '$S'" >&2; exit 2 ;; esac
P3D=${P3D:-target/release/p3d}
LOADGEN=${LOADGEN:-target/release/examples/loadgen}
# Below the ephemeral range (32768 up), where the clients' own ports are.
PORT=$((10000 + RANDOM % 20000))
HZ=$(getconf CLK_TCK)
ticks() { awk '{print $14, $15}' "/proc/$1/stat"; }
case $MODE in
  robots) "$P3D" sim --robots "$N" --map "$MAP" --port "$PORT" >/dev/null 2>&1 & ;;
  factory) "$P3D" sim --factory --map "$MAP" --port "$PORT" >/dev/null 2>&1 & ;;
  *) echo "MODE is robots or factory" >&2; exit 2 ;;
esac
pid=$!
# Wait for the simulator to be gone on the way out, so that a run started right after this
# one never finds it still shutting down (its ports and its clients' connections).
trap 'kill -INT $pid 2>/dev/null || true; wait $pid 2>/dev/null || true' EXIT
# Wait for the last port to listen.
last=$PORT
[ "$MODE" = robots ] && last=$((PORT + N - 1))
for _ in $(seq 1 600); do
  (exec 3<>/dev/tcp/127.0.0.1/$last) 2>/dev/null && break
  sleep 0.1
done
if ! kill -0 $pid 2>/dev/null; then
  echo "the simulator did not start (ports $PORT.. in use?)" >&2
  exit 1
fi
extra=()
[ "$MODE" = robots ] && extra=(ports)
"$LOADGEN" "127.0.0.1:$PORT" "$N" $((S + 5)) "${extra[@]}" >/tmp/fleet_load.$$ &
lg=$!
sleep 5
t0=$(date +%s.%N); read -r u0 s0 < <(ticks $pid)
sleep "$S"
t1=$(date +%s.%N); read -r u1 s1 < <(ticks $pid)
rss=$(awk '/VmRSS/ {print $2}' /proc/$pid/status)
hwm=$(awk '/VmHWM/ {print $2}' /proc/$pid/status)
wait $lg
awk -v u0="$u0" -v u1="$u1" -v s0="$s0" -v s1="$s1" -v t0="$t0" -v t1="$t1" -v hz="$HZ" \
  -v n="$N" -v m="$MODE" -v rss="$rss" -v hwm="$hwm" \
  'BEGIN { f = 100 / hz / (t1 - t0); u = (u1 - u0) * f; s = (s1 - s0) * f;
           printf "p3d sim (%s, %d robots): %.1f%% of a core over %.0f s (user %.1f%%, system %.1f%%), RSS %.0f MiB (peak %.0f MiB)\n",
                  m, n, u + s, t1 - t0, u, s, rss / 1024, hwm / 1024 }'
cat /tmp/fleet_load.$$
got=$(grep -c " 0.00 SIPs per client" /tmp/fleet_load.$$ || true)
rm -f /tmp/fleet_load.$$
if [ "$got" != 0 ]; then
  echo "no client got a SIP: this run measured nothing" >&2
  exit 1
fi
