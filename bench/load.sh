#!/bin/sh
# Load benchmark of `drivetrain serve` on loopback, bounded (bench/load.c): requests/s and p99
# latency of GET of a stored spectrum, and jobs per minute with 2 workers.
# Builds drivetrain in Release, starts it with --workers 2 on a free port and a fresh
# database, runs the client, stops the server with SIGTERM.
# Usage: bench/load.sh [--threads T] [--seconds S] [--max M] [--jobs J]
set -eu
cd "$(dirname "$0")/.."
. bench/serve_lib.sh
cc -O2 -std=c11 -Wall -Wextra -o "$work/load" bench/load.c $(pkg-config --cflags --libs libcurl) -lpthread
bench_serve --workers 2 --http-threads 4
echo "== drivetrain serve --workers 2 on 127.0.0.1:$port ($(nproc) cores)"
"$work/load" "http://127.0.0.1:$port" "$@"
