#!/bin/sh
# Identical points (issue 20): one POST /v1/studies of N points that are all the same job
# (keep dte; with the one baseline of their one speed: N + 1 jobs, 2 physics keys) on `drivetrain serve` with SQLite and 2 workers: how many simulations ran
# (drivetrain_simulations_total), the wall time until the study is final, and the database
# file's growth per job (page_count x page_size after a checkpoint, minus before the POST).
# A second binary runs the same in the same run, for a before/after.
#   bench/identical.sh [BIN] [N] [OLD_BIN]   (defaults: build/release/drivetrain 40000)
set -eu
cd "$(dirname "$0")/.."
BIN=${1:-build/release/drivetrain}
N=${2:-40000}
OLD=${3:-}
work=$(mktemp -d /tmp/dt-bench-identical-XXXXXX)
pid=""
trap 'if [ -n "$pid" ]; then kill "$pid" 2>/dev/null || true; fi; rm -rf "$work"' EXIT INT TERM
# N = A x B points: speed 800..800 in A steps times depth 0.1..0.1 in B (a count is at most
# 10 000 per factor)
A=200
B=$((N / A))
body="{\"base\": {\"scenario\": \"local\", \"output\": {\"duration\": 0.05, \"discard\": 0.01,
  \"sample_rate\": 4000}}, \"factors\": [{\"path\": \"params.engine.speed_rpm\", \"from\": 800,
  \"to\": 800, \"count\": $A}, {\"path\": \"params.defects.local.depth\", \"from\": 0.1,
  \"to\": 0.1, \"count\": $B}], \"keep\": {\"signals\": [\"dte\"]}}"
dbbytes() { sqlite3 "$1" "PRAGMA wal_checkpoint(TRUNCATE);" >/dev/null; sqlite3 "$1" "SELECT page_count * page_size FROM pragma_page_count(), pragma_page_size()"; }
metric() { curl -s "$1/metrics" | sed -n "s/^$2 //p" | head -n 1; }
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); $(date -u +%FT%TZ); N $N"
for bin in $BIN $OLD; do
  rm -rf "$work/db"
  mkdir -p "$work/db"
  "$bin" serve --listen 127.0.0.1:0 --db "$work/db/s.db" --workers 2 \
    --max-study-jobs $((N + 10)) 2>"$work/serve.log" &
  pid=$!
  for _ in $(seq 100); do grep -q "listening on" "$work/serve.log" && break; sleep 0.1; done
  url=http://$(sed -n 's/^listening on //p' "$work/serve.log")
  b0=$(dbbytes "$work/db/s.db")
  s0=$(metric "$url" drivetrain_simulations_total)
  t0=$(date +%s.%N)
  posted=$(curl -s -H 'Content-Type: application/json' -d "$body" "$url/v1/studies")
  id=$(echo "$posted" | sed -n 's/.*"id":"\([0-9a-f]*\)".*/\1/p')
  [ -n "$id" ] || { echo "$bin: POST /v1/studies: $posted"; exit 1; }
  total=0
  while :; do
    st=$(curl -s "$url/v1/studies/$id")
    state=$(echo "$st" | sed -n 's/.*"state":"\([a-z]*\)".*/\1/p')
    total=$(echo "$st" | sed -n 's/.*"total":\([0-9]*\).*/\1/p')
    case $state in succeeded | failed | cancelled) break ;; esac
    sleep 1
  done
  t1=$(date +%s.%N)
  s1=$(metric "$url" drivetrain_simulations_total)
  kill "$pid"
  wait "$pid" 2>/dev/null || true
  pid=""
  b1=$(dbbytes "$work/db/s.db")
  echo "$bin: study $state, $total jobs, $(echo "$s1 - $s0" | bc) simulations, $(echo "$t1 - $t0" | bc | cut -c1-6) s, db $b0 -> $b1 bytes: $(( (b1 - b0) / total )) bytes/job"
done
