#!/bin/sh
# Load benchmark of `drivetrain serve` on loopback, bounded (bench/load.c): requests/s and p99
# latency of GET of a stored spectrum, and jobs per minute with 2 workers.
# Builds drivetrain in Release, starts it with --workers 2 on a free port and a fresh
# database, runs the client, stops the server with SIGTERM.
# Usage: bench/load.sh [--threads T] [--seconds S] [--max M] [--jobs J]
set -eu
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/release -j "$(nproc)" --target drivetrain >/dev/null
work=$(mktemp -d)
trap 'kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT
cc -O2 -std=c11 -Wall -Wextra -o "$work/load" bench/load.c $(pkg-config --cflags --libs libcurl) -lpthread
build/release/server/drivetrain serve --listen 127.0.0.1:0 --db "$work/db/bench.db" \
  --workers 2 --http-threads 4 2>"$work/serve.log" &
pid=$!
port=""
for _ in $(seq 1 200); do
  port=$(sed -n 's/^listening on 127\.0\.0\.1:\([0-9]*\)$/\1/p' "$work/serve.log" | head -n 1)
  [ -n "$port" ] && break
  sleep 0.05
done
[ -n "$port" ] || { echo "server did not start"; cat "$work/serve.log"; exit 1; }
echo "== drivetrain serve --workers 2 on 127.0.0.1:$port ($(nproc) cores)"
"$work/load" "http://127.0.0.1:$port" "$@"
