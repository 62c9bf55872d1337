# Sourced by the server benchmarks (load.sh, plots.sh): builds drivetrain in Release, starts
# `drivetrain serve` on a free loopback port with a fresh database in $work and sets $pid,
# $port and $base; the EXIT trap stops it (SIGTERM) and removes $work.
# Usage: . bench/serve_lib.sh; bench_serve [extra serve flags]
./scripts/install-deps.sh
cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/release -j "$(nproc)" --target drivetrain >/dev/null
work=$(mktemp -d)
pid=""
trap 'if [ -n "$pid" ]; then kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; fi; rm -rf "$work"' EXIT
bench_serve() {
  build/release/server/drivetrain serve --listen 127.0.0.1:0 --db "$work/db/bench.db" "$@" \
    2>"$work/serve.log" &
  pid=$!
  port=""
  for _ in $(seq 1 200); do
    port=$(sed -n 's/^listening on 127\.0\.0\.1:\([0-9]*\)$/\1/p' "$work/serve.log" | head -n 1)
    [ -n "$port" ] && break
    sleep 0.05
  done
  [ -n "$port" ] || { echo "server did not start"; cat "$work/serve.log"; exit 1; }
  base="http://127.0.0.1:$port"
}
