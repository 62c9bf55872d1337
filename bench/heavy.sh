#!/bin/sh
# Cost of a study's table on the server (issue 20): peak RSS and CPU of one
# GET /v1/studies/ID/table of a 40 001-job study, then of four at once with /healthz timed
# meanwhile, for each binary given (e.g. the one before the tables were streamed and the
# one after). The study (200 x 200 identical points of a 0.03 s job: one simulation, the rest
# reuse it) is run once with the first binary, whose database every binary then reads a copy
# of (a newer binary migrates its copy).
# Usage: bench/heavy.sh BIN [BIN...]   (extra serve flags for all: HEAVY_FLAGS="--max-heavy 4")
set -eu
[ $# -ge 1 ] || { echo "usage: bench/heavy.sh BIN [BIN...]" >&2; exit 2; }

. "$(dirname "$0")/serve_start.sh"
serve() { # BIN DB [flags...]
  _b=$1 _d=$2
  shift 2
  serve_start "$_b" "$_d" "$work/serve.log" --workers 2 "$@"
}
stop() { kill "$pid"; wait "$pid" 2>/dev/null || true; pid=""; }
hwm_mb() { awk '/VmHWM/ {printf "%.0f", $2 / 1024}' "/proc/$pid/status"; }
rss_mb() { awk '/VmRSS/ {printf "%.0f", $2 / 1024}' "/proc/$pid/status"; }
cpu_s() { awk -v t="$(getconf CLK_TCK)" '{printf "%.2f", ($14 + $15) / t}' "/proc/$pid/stat"; }

# The study, run to the end by the first binary.
serve "$1" "$work/study.db"
python3 -c "
import json
print(json.dumps({'base': {'scenario': 'local', 'output': {'duration': 0.04, 'discard': 0.01,
    'sample_rate': 4000}}, 'factors': [{'path': 'params.engine.speed_rpm', 'values': [800] * 200},
    {'path': 'params.defects.local.depth', 'values': [0.1] * 200}]}))" >"$work/study.json"
id=$(curl -s -X POST -H 'Content-Type: application/json' --data @"$work/study.json" \
  "$base/v1/studies" | python3 -c 'import json, sys; print(json.load(sys.stdin)["id"])')
while [ "$(curl -s "$base/v1/studies/$id" | python3 -c \
  'import json, sys; print(json.load(sys.stdin)["state"])')" != succeeded ]; do sleep 2; done
stop
echo "study $id: 40 001 jobs; machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"

for b in "$@"; do
  echo "== $b"
  cp "$work/study.db" "$work/copy.db"
  # shellcheck disable=SC2086
  serve "$b" "$work/copy.db" ${HEAVY_FLAGS:-}
  curl -s -o /dev/null "$base/v1/studies/$id"
  r0=$(rss_mb) c0=$(cpu_s)
  t=$(curl -s -o "$work/t.csv" -w '%{time_total}' "$base/v1/studies/$id/table")
  echo "one table: $(wc -c <"$work/t.csv") bytes in ${t} s; CPU $(echo "$(cpu_s) - $c0" | bc) s;" \
       "RSS $r0 MB before, peak $(hwm_mb) MB"
  stop
  cp "$work/study.db" "$work/copy.db"
  # shellcheck disable=SC2086
  serve "$b" "$work/copy.db" ${HEAVY_FLAGS:-}
  curl -s -o /dev/null "$base/v1/studies/$id"
  r0=$(rss_mb) c0=$(cpu_s)
  readers=""
  for k in 1 2 3 4; do
    curl -s -o /dev/null -w '%{http_code}\n' "$base/v1/studies/$id/table" >"$work/code$k" &
    readers="$readers $!"
  done
  : >"$work/hz"
  while for r in $readers; do kill -0 "$r" 2>/dev/null && break; done; do
    curl -s -o /dev/null -w '%{time_total}\n' "$base/healthz" >>"$work/hz"
    sleep 0.2
  done
  for r in $readers; do wait "$r"; done
  echo "four tables at once: answers $(cat "$work"/code? | sort | uniq -c | tr -s ' \n' ' ');" \
       "CPU $(echo "$(cpu_s) - $c0" | bc) s; RSS $r0 MB before, peak $(hwm_mb) MB;" \
       "/healthz meanwhile: $(sort -n "$work/hz" | awk '{v[NR] = $1} END {printf "%d calls, median %.3f s, max %.3f s", NR, v[int((NR + 1) / 2)], v[NR]}')"
  stop
done
