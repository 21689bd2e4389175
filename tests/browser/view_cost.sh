#!/usr/bin/env bash
# Usage: cargo build --release && (cd tests/browser && npm ci) && tests/browser/view_cost.sh
# Needs /usr/bin/chromium. Uses loopback ports 18301-18303 (robots) and 18381-18382 (pages).
# CPU of `p3d connect --behave wallfollow` (10 Hz SIPs) over 60 s: plain, --view with no
# viewer, --view with headless Chromium showing the page. CPU from /proc/PID/stat.
set -u
cd "$(dirname "$0")"; BROWSER_DIR=$PWD
P3D=${P3D:-$PWD/../../target/release/p3d}
OUT=$(mktemp -d); cd "$OUT"
$P3D sim --port 18301 --robots 3 --map mapping-room > sim.log 2>&1 &
SIM=$!
sleep 1
$P3D connect 127.0.0.1:18301 --behave wallfollow --duration 75 > a.log 2>&1 &
A=$!
$P3D connect 127.0.0.1:18302 --behave wallfollow --view 127.0.0.1:18381 --duration 75 > b.log 2>&1 &
B=$!
$P3D connect 127.0.0.1:18303 --behave wallfollow --view 127.0.0.1:18382 --duration 75 > c.log 2>&1 &
C=$!
sleep 2
(cd "$BROWSER_DIR" && node hold.mjs http://127.0.0.1:18382/ 70 > "$OUT/browser.log" 2>&1 &)
sleep 3
tk=$(getconf CLK_TCK)
cpu() { awk '{print $14+$15}' /proc/$1/stat; }
rss() { awk '/VmRSS/{print $2}' /proc/$1/status; }
a0=$(cpu $A); b0=$(cpu $B); c0=$(cpu $C)
sleep 60
a1=$(cpu $A); b1=$(cpu $B); c1=$(cpu $C)
echo "ticks/s $tk"
echo "plain:            $(( a1-a0 )) ticks in 60 s = $(echo "scale=3; ($a1-$a0)*100/($tk*60)" | bc)% of a core, RSS $(rss $A) kB"
echo "view, no viewer:  $(( b1-b0 )) ticks in 60 s = $(echo "scale=3; ($b1-$b0)*100/($tk*60)" | bc)% of a core, RSS $(rss $B) kB"
echo "view + Chromium:  $(( c1-c0 )) ticks in 60 s = $(echo "scale=3; ($c1-$c0)*100/($tk*60)" | bc)% of a core, RSS $(rss $C) kB"
wait $A $B $C
kill $SIM
sleep 6
cat browser.log
