#!/bin/sh
# Study benchmark (issue 13): a study of N default jobs (local scenario, depth 0..0.5 in N-1
# steps, plus the baseline) on 2 workers of `drivetrain serve`, against the bare core's rate
# measured in the same run: `drivetrain study` (the same simulation and diagnostics per job,
# in process, no store) on BARE jobs with 2 threads. Reports wall time, jobs per minute and
# CPU seconds per job of both (CPU time is the fair figure on a shared machine), the
# service's rate as a share of the bare one (target >= 90 %), the database's size and bytes
# per job, and the time to serve the table (CSV, every column) and the ranking.
# Usage: bench/study.sh [BIN] [N] [BARE]   (defaults: build/release/drivetrain 1000 60)
set -eu
cd "$(dirname "$0")/.."
BIN=${1:-build/release/drivetrain}
N=${2:-1000}
BARE=${3:-60}
if [ ! -x "$BIN" ]; then
  cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build build/release -j 2 --target drivetrain >/dev/null
fi
tmp=$(mktemp -d)
trap 'kill "$pid" 2>/dev/null; rm -rf "$tmp"' EXIT INT TERM
study() { # count, depth from
  printf '{"base": {"scenario": "local"}, "factors": [{"path": "params.defects.local.depth", "from": %s, "to": 0.5, "count": %s}]}' "$2" "$1"
}
cpu() { awk '{print $14 + $15 + $16 + $17}' "/proc/$1/stat"; } # utime+stime (+children), ticks
hz=$(getconf CLK_TCK)

echo "== bare core: drivetrain study, $BARE jobs, 2 threads"
study $((BARE - 1)) 0.003 > "$tmp/bare.json"
s=$(date +%s.%N)
/usr/bin/time -f "%U %S" -o "$tmp/bare.time" "$BIN" study "$tmp/bare.json" --out "$tmp/bare" --threads 2 --quiet
e=$(date +%s.%N)
bare_wall=$(echo "$e - $s" | bc -l)
bare_cpu=$(awk '{print $1 + $2}' "$tmp/bare.time")
echo "$BARE $bare_wall $bare_cpu" | awk '{printf "wall %.1f s, %.1f jobs/min; CPU %.3f s/job\n", $2, $1 / $2 * 60, $3 / $1}'

echo "== service: $N jobs on 2 workers"
. "$(dirname "$0")/../tests/lib/serve.sh"
SERVE_TRIES=200 serve_spawn "$tmp/serve.log" "$tmp/serve.port" \
  "$BIN" serve --listen 127.0.0.1:0 --db "$tmp/db.sqlite" --workers 2 || true
pid=$serve_pid
url=$serve_url
study $((N - 1)) 0 > "$tmp/study.json"
c0=$(cpu $pid)
s=$(date +%s.%N)
id=$(curl -s -X POST -H "Content-Type: application/json" --data-binary @"$tmp/study.json" "$url/v1/studies" | sed 's/^{"id":"\([0-9a-f]*\)".*/\1/')
grep "accepted" "$tmp/serve.log" | tail -1
while :; do
  st=$(curl -s "$url/v1/studies/$id")
  case "$st" in *'"queued":0,"running":0'*) break ;; esac
  sleep 1
done
e=$(date +%s.%N)
c1=$(cpu $pid)
wall=$(echo "$e - $s" | bc -l)
echo "$st" | sed 's/.*"jobs":\({[^}]*}\).*/jobs \1/'
echo "$N $wall $c0 $c1 $hz" | awk '{printf "wall %.1f s, %.1f jobs/min; CPU %.3f s/job\n", $2, $1 / $2 * 60, ($4 - $3) / $5 / $1}'
echo "$N $wall $c0 $c1 $hz $BARE $bare_wall $bare_cpu" | awk '{
  printf "service / bare: %.1f %% by wall rate, %.1f %% by CPU per job\n",
    ($1 / $2) / ($6 / $7) * 100, ($8 / $6) / (($4 - $3) / $5 / $1) * 100 }'
for f in table ranking; do
  q=""; [ $f = ranking ] && q="?top=20"
  curl -s -o "$tmp/$f.out" -w "$f: %{http_code} %{size_download} bytes in %{time_total} s\n" "$url/v1/studies/$id/$f$q"
done
curl -s -o /dev/null -w "table (dte, 5 indicators): %{time_total} s\n" \
  "$url/v1/studies/$id/table?signals=dte&indicators=rms,kurtosis,pinion.fm4,pinion.na4,pinion.ser"
kill -TERM "$pid"; wait "$pid" || true
db=$(du -b "$tmp"/db.sqlite* | awk '{s += $1} END {print s}')
echo "$db $N" | awk '{printf "database: %.1f MB, %.1f kB per job (10 000 jobs: %.0f MB)\n", $1 / 1e6, $1 / $2 / 1e3, $1 / $2 * 1e4 / 1e6}'
