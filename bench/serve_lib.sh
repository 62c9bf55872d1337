# Sourced by the server benchmarks (load.sh, plots.sh): builds drivetrain in Release, starts
# `drivetrain serve` on a free loopback port with a fresh database in $work and sets $pid,
# $port and $base; the EXIT trap (bench/serve_start.sh) stops it (SIGTERM) and removes $work.
# Usage: . bench/serve_lib.sh; bench_serve [extra serve flags]
./scripts/install-deps.sh
cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/release -j "$(nproc)" --target drivetrain >/dev/null
. bench/serve_start.sh
bench_serve() {
  serve_start build/release/drivetrain "$work/db/bench.db" "$work/serve.log" "$@"
}
