#!/usr/bin/env bash
# CPU cost of the ROS 2 bridge: `p3d sim --robots N` with and without --ros2, CPU from
# /proc/PID/stat (utime + stime) over S seconds after a 5 s warm-up, loopback Zenoh only.
# With SUBSCRIBE=1 a Python eclipse-zenoh peer (VENV/bin/python) subscribes to every topic
# of every robot, so that every sample is really sent.
# Usage: tests/ros2/cost.sh [P3D=target/release/p3d] [N=100] [S=30]
set -euo pipefail
P3D=${1:-target/release/p3d}
N=${2:-100}
S=${3:-30}
VENV=${VENV:-/tmp/p3dvenv}
HZ=$(getconf CLK_TCK)
ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }
measure() {
  local label=$1; shift
  local zport=$((17000 + RANDOM % 1000))
  local cfg
  cfg=$(mktemp --suffix=.json5)
  printf '{mode:"peer",listen:{endpoints:["tcp/127.0.0.1:%s"]},connect:{endpoints:[]},scouting:{multicast:{enabled:false},gossip:{enabled:false}}}' "$zport" >"$cfg"
  local zen=()
  [[ " $* " == *" --ros2 "* ]] && zen=(--zenoh-config "$cfg")
  "$P3D" sim --robots "$N" --port $((20000 + RANDOM % 20000)) "$@" "${zen[@]}" >/dev/null 2>&1 &
  local pid=$!
  local sub=""
  sleep 5
  if [ "${SUBSCRIBE:-0}" = 1 ] && [[ " $* " == *" --ros2 "* ]]; then
    "$VENV/bin/python" -c "
import zenoh, time, json
c = zenoh.Config()
c.insert_json5('mode', '\"peer\"'); c.insert_json5('scouting/multicast/enabled', 'false')
c.insert_json5('scouting/gossip/enabled', 'false'); c.insert_json5('listen/endpoints', '[]')
c.insert_json5('connect/endpoints', json.dumps(['tcp/127.0.0.1:$zport']))
s = zenoh.open(c); n = [0]
sub = s.declare_subscriber('0/**', lambda x: n.__setitem__(0, n[0] + 1))
time.sleep($S + 3); print('subscriber got', n[0], 'samples')
" &
    sub=$!
    sleep 2
  fi
  local t0 c0 t1 c1
  t0=$(date +%s.%N); c0=$(ticks $pid)
  sleep "$S"
  t1=$(date +%s.%N); c1=$(ticks $pid)
  awk -v c0="$c0" -v c1="$c1" -v t0="$t0" -v t1="$t1" -v hz="$HZ" -v n="$N" -v l="$label" \
    'BEGIN { p = 100 * (c1 - c0) / hz / (t1 - t0); printf "%-36s %6.2f%% of a core (%5.3f%% per robot)\n", l, p, p / n }'
  kill -INT $pid; wait $pid 2>/dev/null || true
  if [ -n "$sub" ]; then wait "$sub" || true; fi
  rm -f "$cfg"
}
[ "${ONLY_SUBSCRIBED:-0}" = 1 ] || measure "sim --robots $N" --no-odometry-error
[ "${ONLY_SUBSCRIBED:-0}" = 1 ] || measure "sim --robots $N --ros2" --no-odometry-error --ros2
SUBSCRIBE=1 measure "sim --robots $N --ros2, subscribed" --no-odometry-error --ros2
