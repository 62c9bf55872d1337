#!/bin/sh
# Benchmarks in Release: the core solvers side by side (bench/core_bench.c), the default
# solver against CVODE judged by a converged reference (bench/solver_bench.c, when SUNDIALS
# is installed: WITH_BENCH=1 install-deps), a whole `drivetrain run --scenario local`
# writing all its files (best and median of 7), the write phase (bench/write_bench.c), the
# diagnostics' and the measurement chain's cost (bench/diag_bench.c, bench/chain_bench.c),
# then the plot benchmark (bench/plots.sh).
# Usage: bench/run.sh [--quick]
set -eu
cd "$(dirname "$0")/.."
WITH_BENCH=1 ./scripts/install-deps.sh
cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/release -j "$(nproc)" >/dev/null
echo "== core solvers, default job of each scenario"
build/release/bench/core_bench "$@"
if [ -x build/release/bench/solver_bench ]; then
  echo "== default solver and CVODE against a converged reference (all signals' labelled lines)"
  build/release/bench/solver_bench "$@" --no-ref-check --cvode-tol 1e-7 --cvode-tol 1e-8 \
    --cvode-tol 1e-9
fi
if [ -x build/release/drivetrain ]; then
  echo "== drivetrain run --scenario local (all files written), 7 runs"
  out=$(mktemp -d)
  for i in 1 2 3 4 5 6 7; do
    rm -rf "$out/run"
    s=$(date +%s.%N)
    build/release/drivetrain run --scenario local --out "$out/run" >/dev/null 2>&1
    e=$(date +%s.%N)
    echo "$e - $s" | bc -l
  done | sort -n | awk '{a[NR]=$1} END {printf "best %.3f s, median %.3f s\n", a[1], a[4]}'
  echo "files: $(find "$out/run" -type f | wc -l), $(du -sh "$out/run" | cut -f1)"
  rm -rf "$out"
fi
echo "== the write phase: api_fmt_float beside the formatter it replaced, whole runs"
build/release/bench/write_bench "$@"
echo "== diagnostics: a job with and without them (CPU seconds)"
build/release/bench/diag_bench "$@"
echo "== the measurement chain: output.anti_alias 1 against 0 (CPU seconds, commit $(git rev-parse --short HEAD 2>/dev/null || echo '?'))"
build/release/bench/chain_bench "$@"
echo "== plots of stored jobs over HTTP"
./bench/plots.sh
echo "== diagnostics over HTTP"
./bench/diag_http.sh
