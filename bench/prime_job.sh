#!/bin/sh
# A job of prime record length on the server (issue 20): 1 s kept at 599 999 Hz (599 999
# samples, prime) and at 600 000 Hz (7-smooth), one after the other on a fresh database per
# binary: the job's time on the server (claim to results stored, finished_at - started_at),
# and the same job through drivetrain run --signals dte (one signal's record and spectrum
# written, every signal's diagnostics in job.json).
# Usage: bench/prime_job.sh BIN [BIN...]
set -eu
[ $# -ge 1 ] || { echo "usage: bench/prime_job.sh BIN [BIN...]" >&2; exit 2; }
. "$(dirname "$0")/serve_start.sh"
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
for b in "$@"; do
  rm -rf "$work/db"
  serve_start "$b" "$work/db/bench.db" "$work/serve.log" --workers 1
  for fs in 599999 600000; do
    body="{\"scenario\": \"local\", \"output\": {\"duration\": 1.1, \"discard\": 0.1, \"sample_rate\": $fs}}"
    id=$(curl -s -X POST -H 'Content-Type: application/json' --data "$body" "$base/v1/jobs" |
      python3 -c 'import json, sys; print(json.load(sys.stdin)["id"])')
    while :; do
      curl -s "$base/v1/jobs/$id" >"$work/job.json"
      st=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["state"])' "$work/job.json")
      [ "$st" = queued ] || [ "$st" = running ] || break
      sleep 0.5
    done
    echo "$b $fs Hz: $st, $(python3 -c '
import json, sys, datetime
j = json.load(open(sys.argv[1]))
t = lambda s: datetime.datetime.strptime(s, "%Y-%m-%dT%H:%M:%S.%fZ")
print("%.1f s claim to stored" % (t(j["finished_at"]) - t(j["started_at"])).total_seconds())' "$work/job.json")"
    rm -rf "$work/run"
    echo "$body" >"$work/job_in.json"
    /usr/bin/time -f "  drivetrain run --signals dte: %e s" \
      "$b" run "$work/job_in.json" --out "$work/run" --signals dte --quiet 2>&1 | tail -n 1
  done
  kill "$pid"
  wait "$pid" 2>/dev/null || true
  pid=""
done
