#!/bin/sh
# Memory of `drivetrain study` (issue 20): a study of N jobs (local scenario, depth 0..0.5 in
# N steps, plus the baseline; DURATION s records, 0 = the default job) on 2 threads under
# /usr/bin/time -v, its RSS sampled every 0.1 s. Reports the peak RSS of the whole process
# (the end builds the ranking and the table and starts the renderer for the plots) and the
# peak while jobs were running (while the 2 worker threads live), then per job.
# With OLD_BIN, the same for that binary (e.g. a build of an earlier commit).
# Usage: bench/study_rss.sh [BIN] [N] [DURATION] [OLD_BIN]
#        (defaults: build/release/drivetrain 1000 0.2)
set -eu
cd "$(dirname "$0")/.."
BIN=${1:-build/release/drivetrain}
N=${2:-1000}
DUR=${3:-0.2}
OLD=${4:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT INT TERM
if [ "$DUR" = 0 ]; then out='{}'
else out=$(awk -v d="$DUR" 'BEGIN { printf "{\"duration\": %s, \"discard\": %s}", d, d / 2 }'); fi
printf '{"base": {"scenario": "local", "output": %s}, "factors": [{"path": "params.defects.local.depth", "from": 0, "to": 0.5, "count": %s}]}' \
  "$out" "$N" > "$tmp/study.json"
measure() { # NAME BIN
  name=$1 bin=$2
  rm -rf "$tmp/out"
  /usr/bin/time -v -o "$tmp/time" "$bin" study "$tmp/study.json" --out "$tmp/out" --quiet &
  p=$!
  run_peak=0
  while kill -0 $p 2>/dev/null; do
    kid=$(pgrep -P $p -n 2>/dev/null || true)
    set -- $(awk '/^VmRSS/ { r = $2 } /^Threads/ { t = $2 } END { print r + 0, t + 0 }' \
      "/proc/${kid:-x}/status" 2>/dev/null || echo 0 0)
    r=$1
    # the run: the 2 workers are alive (the end's ranking and table are the main thread's)
    if [ "$2" -ge 3 ] && [ ! -e "$tmp/out/table.csv" ] && [ "$r" -gt "$run_peak" ]; then
      run_peak=$r
    fi
    sleep 0.1
  done
  wait $p
  peak=$(awk -F: '/Maximum resident/ { gsub(/ /, "", $2); print $2 }' "$tmp/time")
  wall=$(awk '/Elapsed/ { print $NF }' "$tmp/time")
  cpu=$(awk -F: '/User time|System time/ { s += $2 } END { printf "%.1f", s }' "$tmp/time")
  disk=$(du -sm "$tmp/out" | cut -f1)
  echo "$name: $((N + 1)) jobs, wall $wall, CPU $cpu s, output $disk MB, peak RSS $((peak / 1024)) MB, while running $((run_peak / 1024)) MB" \
       "($(awk -v a="$run_peak" -v n="$N" 'BEGIN { printf "%.1f", a / (n + 1) }') kB per job)"
}
echo "== drivetrain study, $((N + 1)) jobs of ${DUR} s (0: default), 2 threads; load $(cut -d' ' -f1-3 /proc/loadavg)"
measure new "$BIN"
[ -z "$OLD" ] || measure old "$OLD"
