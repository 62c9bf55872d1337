#!/bin/sh
# Diagnostics over HTTP: GET /v1/compare of two stored default jobs at 40 dB (K = 32 noise
# draws of every indicator from the stored TSA and records; the measurable channels, the
# default, and all 51 signals) and the TSA plot (kind=tsa, 1200x600): curl's total time on
# loopback, median of 7; the plot cold (a new width each time, not in the cache) and cached.
# Usage: bench/diag_http.sh
set -eu
cd "$(dirname "$0")/.."
. bench/serve_lib.sh
bench_serve --workers 2
t() { curl -sf -o /dev/null -w '%{time_total}\n' "$base$1"; }
ms_median() { sort -n | awk '{a[NR]=$1} END {printf "%6.1f", a[int((NR+1)/2)]*1000}'; }
loc=$(submit local); hea=$(submit healthy)
wait_done "$loc"; wait_done "$hea"
t "/v1/jobs/$loc/plots/dte.png?kind=tsa" > /dev/null # render threads start
echo "== diagnostics of stored default jobs, ms, median of 7 ($(nproc) cores)"
printf '%-44s %8s\n' request ms
printf '%-44s %8s\n' "/v1/compare (base healthy, with local)" \
  "$(for i in 1 2 3 4 5 6 7; do t "/v1/compare?base=$hea&with=$loc"; done | ms_median)"
printf '%-44s %8s\n' "/v1/compare channels=all" \
  "$(for i in 1 2 3 4 5 6 7; do t "/v1/compare?base=$hea&with=$loc&channels=all"; done | ms_median)"
printf '%-44s %8s\n' "/tsa/dte (json, 1500 points)" \
  "$(for i in 1 2 3 4 5 6 7; do t "/v1/jobs/$loc/tsa/dte"; done | ms_median)"
printf '%-44s %8s\n' "/lines/dte" \
  "$(for i in 1 2 3 4 5 6 7; do t "/v1/jobs/$loc/lines/dte"; done | ms_median)"
printf '%-44s %8s\n' "spectra/dte?kind=envelope" \
  "$(for i in 1 2 3 4 5 6 7; do t "/v1/jobs/$loc/spectra/dte?kind=envelope"; done | ms_median)"
for p in "kind=tsa" "kind=tsa&view=difference&compare=$hea"; do
  c=$(for w in 1200 1201 1202 1203 1204 1205 1206; do t "/v1/jobs/$loc/plots/dte.png?$p&width=$w"; done | ms_median)
  h=$(for i in 1 2 3 4 5 6 7; do t "/v1/jobs/$loc/plots/dte.png?$p&width=1200"; done | ms_median)
  printf '%-44s %8s (cached %s)\n' "plot dte $(echo "$p" | sed "s/$hea/H/") cold" "$c" "$h"
done
