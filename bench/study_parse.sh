#!/bin/sh
# Study parse benchmark (issue 20): the 160 KB study of the issue (8 factors x 10 000 values
# of one digit, random design of SAMPLES points) POSTed to `drivetrain serve` (SQLite, no
# job run: the study is cancelled at once), then GET of one of its jobs (its input is made
# from the parsed study), then the same GET after a restart (the study cache is empty: the
# study is loaded back from its stored canonical input), and a 100 000-point grid (every
# point checked). Reports each request's wall time (curl) and the server's CPU seconds over
# it (utime + stime from /proc). Run it against an older binary for the figures before.
# Usage: bench/study_parse.sh [BIN] [SAMPLES]   (defaults: build/release/drivetrain 10000)
set -eu
cd "$(dirname "$0")/.."
BIN=${1:-build/release/drivetrain}
SAMPLES=${2:-10000}
if [ ! -x "$BIN" ]; then
  cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build build/release -j 2 --target drivetrain >/dev/null
fi
tmp=$(mktemp -d)
pid=
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; rm -rf "$tmp"' EXIT INT TERM
hz=$(getconf CLK_TCK)
cpu() { awk '{print $14 + $15}' "/proc/$1/stat"; }
. "$(dirname "$0")/../tests/lib/serve.sh"
start() {
  : > "$tmp/serve.log"
  SERVE_TRIES=200 serve_spawn "$tmp/serve.log" "$tmp/serve.port" \
    "$BIN" serve --listen "127.0.0.1:${1:-0}" --db "$tmp/db.sqlite" --workers 1 || true
  pid=$serve_pid
  url=$serve_url
}
# timed METHOD PATH [BODY_FILE]: "LABEL: status, wall ms, server CPU ms"
timed() {
  label=$1 method=$2 path=$3 file=${4:-}
  c0=$(cpu $pid)
  if [ -n "$file" ]; then
    out=$(curl -s -o "$tmp/out" -w "%{http_code} %{time_total}" -X "$method" \
      -H "Content-Type: application/json" --data-binary @"$file" "$url$path")
  else
    out=$(curl -s -o "$tmp/out" -w "%{http_code} %{time_total}" -X "$method" "$url$path")
  fi
  c1=$(cpu $pid)
  echo "$out $c0 $c1 $hz" | awk -v l="$label" '{printf "%-34s %s, %8.1f ms wall, %8.0f ms server CPU\n", l, $1, $2 * 1000, ($4 - $3) / $5 * 1000}'
}

awk -v n="$SAMPLES" 'BEGIN {
  split("params.engine.cylinders params.engine.Tp params.engine.Tpm params.brake.N params.damping.lambda params.clutch.epsilon params.defects.profile.harmonics output.noise.snr_db", p, " ")
  printf "{\"base\": {\"output\": {\"duration\": 0.2, \"discard\": 0.1}}, \"design\": {\"kind\": \"random\", \"samples\": %d, \"seed\": 1}, \"factors\": [", n
  for (i = 1; i <= 8; i++) {
    printf "%s{\"path\": \"%s\", \"values\": [", (i > 1 ? ", " : ""), p[i]
    for (j = 0; j < 10000; j++) printf "%s%d", (j ? "," : ""), j % 9 + 1
    printf "]}"
  }
  printf "]}"
}' > "$tmp/big.json"
awk 'BEGIN {
  printf "{\"base\": {\"scenario\": \"local\", \"output\": {\"duration\": 0.2, \"discard\": 0.1}}, \"factors\": ["
  printf "{\"path\": \"params.defects.local.tooth\", \"from\": 0, \"to\": 9, \"count\": 10}, "
  printf "{\"path\": \"params.gear.Z12\", \"from\": 10, \"to\": 109, \"count\": 100}, "
  printf "{\"path\": \"params.engine.speed_rpm\", \"from\": 600, \"to\": 3000, \"count\": 99}]}"
}' > "$tmp/grid.json"
echo "== $BIN; study body $(wc -c < "$tmp/big.json") bytes, $SAMPLES samples; $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
start
timed "POST /v1/studies (160 KB, random)" POST /v1/studies "$tmp/big.json"
id=$(sed -n 's/^{"id":"\([0-9a-f]*\)".*/\1/p' "$tmp/out")
[ -n "$id" ] || { cat "$tmp/out"; exit 1; }
curl -s -o /dev/null -X POST "$url/v1/studies/$id/cancel"
job=$(curl -s "$url/v1/studies/$id/table" | sed -n '3p' | cut -d, -f1)
timed "GET /v1/jobs/{id} (cached)" GET "/v1/jobs/$job"
port=${url##*:}
kill -TERM "$pid"; wait "$pid" || true
start "$port"
timed "GET /v1/jobs/{id} (after restart)" GET "/v1/jobs/$job"
timed "GET /v1/studies/{id}" GET "/v1/studies/$id"
timed "POST /v1/studies (grid, 99 000 points)" POST /v1/studies "$tmp/grid.json"
sed -n 's/.*study [0-9a-f]* accepted: \(.*\)/  of which the store insert: \1/p' "$tmp/serve.log"
kill -TERM "$pid"; wait "$pid" || true
pid=
