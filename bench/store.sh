#!/bin/sh
# Store benchmark (issue 20): a study of N identical points through the store, on SQLite
# and on PostgreSQL (a throwaway cluster, scripts/pg-cluster.sh), each N on a fresh
# database: bytes per job row once every job succeeded by reusing the one result, and the
# time of the study's delete (bench/store_bench.c). With a second binary (store_bench
# built against an older libdtstore) both run side by side in the same run.
#   bench/store.sh [STORE_BENCH] [OLD_STORE_BENCH] [N...]
#   (defaults: build/release/bench/store_bench, none, 1000 10000 100000)
# OLD_TIMEOUT (default 300 s) bounds each old run (a quadratic delete may not end).
# The summary stored is a real one: `drivetrain run` of a 0.5 s local-scenario job
# (DRIVETRAIN, default beside STORE_BENCH: ../drivetrain).
set -eu
cd "$(dirname "$0")/.."
NEW=${1:-build/release/bench/store_bench}
OLD=${2:-}
[ $# -ge 2 ] && shift 2 || shift $#
NS=${*:-1000 10000 100000}
DT=${DRIVETRAIN:-$(dirname "$NEW")/../drivetrain}
work=$(mktemp -d /tmp/dt-bench-store-XXXXXX)
pg="$work/pg"
trap 'scripts/pg-cluster.sh stop "$pg" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT INT TERM
echo '{"scenario":"local","output":{"duration":0.5,"discard":0.1,"sample_rate":10000}}' |
  "$DT" run - --out "$work/run" --quiet
url=$(scripts/pg-cluster.sh start "$pg")
sep='?'
case $url in *\?*) sep='&' ;; esac
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); $(date -u +%FT%TZ)"
# one LIMIT BIN WHERE N: one line of store_bench (its end says when the limit cut it)
one() {
  rc=0
  timeout "$1s" "$2" "$3" "$work/run/job.json" "$4" >"$work/out" 2>/dev/null || rc=$?
  line=$(grep '^N' "$work/out" || true)
  [ "$rc" = 0 ] || line="$line... not done within $1 s"
  echo "$line"
}
i=0
for n in $NS; do
  for which in new old; do
    bin=$NEW
    [ "$which" = old ] && bin=$OLD
    [ -n "$bin" ] || continue
    lim=0
    [ "$which" = old ] && lim=${OLD_TIMEOUT:-300}
    i=$((i + 1))
    rm -f "$work/s.db"*
    printf '%s sqlite     ' "$which"
    one "$lim" "$bin" "$work/s.db" "$n"
    db="bench_store_$i"
    scripts/pg-cluster.sh psql "$pg" -q -c "CREATE DATABASE $db OWNER drivetrain" >/dev/null
    printf '%s postgresql ' "$which"
    one "$lim" "$bin" "$url${sep}dbname=$db" "$n"
    scripts/pg-cluster.sh psql "$pg" -q -c "DROP DATABASE $db WITH (FORCE)" >/dev/null
  done
done
