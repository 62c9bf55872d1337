#!/bin/sh
# Plot benchmark: time to serve the PNG of a stored job over HTTP (curl's total time on
# loopback), for the dte spectrum and the y2_dot time plot at 1200x600, side by side:
#   first   the first plot the daemon draws (render threads and OSMesa contexts start)
#   cold    not in the cache: each request a new width (1200..1204 px), median of 5
#   cached  the same request again, median of 5
# and a healthy/local comparison of each. Two default-size jobs (local, healthy: 20 000
# samples, 10 001 spectrum bins) are simulated first.
# Usage: bench/plots.sh
set -eu
cd "$(dirname "$0")/.."
. bench/serve_lib.sh
bench_serve --workers 2
t() { curl -sf -o /dev/null -w '%{time_total}\n' "$base$1"; }
ms_median() { sort -n | awk '{a[NR]=$1} END {printf "%6.1f", a[int((NR+1)/2)]*1000}'; }
loc=$(submit local); hea=$(submit healthy)
wait_done "$loc"; wait_done "$hea"
echo "== plots of stored default jobs, 1200x600, ms ($(nproc) cores)"
printf '%-34s %8s %8s %8s\n' plot first cold cached
first=1
for p in "dte.png?kind=spectrum" "y2_dot.png?kind=time" \
         "dte.png?kind=spectrum&compare=$hea" "y2_dot.png?kind=time&compare=$hea"; do
  url="/v1/jobs/$loc/plots/$p"
  if [ $first = 1 ]; then f=$(echo "$(t "$url")" | ms_median); first=0; else f="     -"; fi
  c=$(for w in 1200 1201 1202 1203 1204; do t "$url&width=$w"; done | ms_median)
  h=$(for i in 1 2 3 4 5; do t "$url&width=1200"; done | ms_median)
  printf '%-34s %8s %8s %8s\n' "$(echo "$p" | sed "s/$hea/H/")" "$f" "$c" "$h"
done
