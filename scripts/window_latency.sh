#!/usr/bin/env bash
# The editor's drag-to-screen latency in a real window: Xvfb (llvmpipe/lavapipe), the release
# editor on its built-in scene, xdotool dragging the rightmost cage vertex in N steps of 2 px
# every STEP_MS, and the editor's own log (BDH_LATENCY_LOG) of where each result's time went.
# Prints the medians. Needs xvfb, xdotool, x11-apps and imagemagick (Debian packages).
# Usage: scripts/window_latency.sh [N=60] [STEP_MS=40]
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-60}
step=${2:-40}
cargo build --release -q -p editor
display=:$((90 + RANDOM % 9))
log=$(mktemp)
shot=$(mktemp --suffix .png)
Xvfb "$display" -screen 0 1400x900x24 -nolisten tcp >/dev/null 2>&1 &
xvfb=$!
trap 'kill $editor $xvfb 2>/dev/null || true; rm -f "$log" "$shot"' EXIT
sleep 2
export DISPLAY=$display
BDH_LATENCY_LOG=$log target/release/editor >/dev/null 2>&1 &
editor=$!
for _ in $(seq 1 100); do [ -s "$log" ] && break; sleep 0.2; done
sleep 1
# The rightmost pixel of the handles' fill colour is a cage vertex.
xwd -root | convert xwd:- "$shot"
read -r x y < <(convert "$shot" txt:- | grep -i "#78C8FF" | sed 's/^\([0-9]*\),\([0-9]*\):.*/\1 \2/' | sort -n -k1 | tail -1)
x=$((x - 4))
: > "$log"
xdotool mousemove "$x" "$y"; sleep 0.3; xdotool mousedown 1; sleep 0.2
for _ in $(seq 1 "$n"); do
  xdotool mousemove_relative -- 2 1
  sleep "$(echo "scale=3; $step / 1000" | bc)"
done
xdotool mouseup 1
sleep 1
python3 - "$log" <<'PY'
import statistics, sys
rows = [dict(zip(l.split()[0::2], l.split()[1::2])) for l in open(sys.argv[1]) if l.strip()]
drag = [r for r in rows if r["drag"] == "true"]
med = lambda k: statistics.median(float(r[k]) for r in drag)
print(f"{len(drag)} results shown during the drag (of {len(rows)} logged)")
for k in ["worker", "waited", "sent", "drained", "shown", "frame"]:
    print(f"  median {k:8} {med(k):7.1f} ms")
PY
