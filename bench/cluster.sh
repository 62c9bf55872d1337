#!/bin/sh
# Cluster benchmark (issue 14): `drivetrain serve` nodes of one worker each on one
# PostgreSQL 15 (scripts/pg-cluster.sh, but durable as a real server: fsync,
# synchronous_commit and full_page_writes on), all in one run so the ratios are side by side:
#  1. throughput of 1, 2 and 3 nodes, each on a fresh database: a study of JOBS default jobs
#     (~0.2-0.3 s CPU each, summaries only: the simulation dominates; the target is >= 1.8x
#     for 2 nodes on 2 cores; 3 nodes have no third core), then TINY single jobs of ~5 ms
#     with their whole records (the store dominates: what the database costs per job).
#     Rate = jobs / (last finished_at - first started_at), from the store; CPU seconds of
#     the node processes per job beside it (the fair figure on a shared machine); what the
#     database saw per job: WAL bytes and commits (pg_stat_database).
#  2. claim latency: one job at a time, started_at - created_at (the store's clock, ms),
#     median / 90th percentile / max: posted to an idle node (it claims from its own
#     memory), posted to a busy node (the other, idle node claims it from the store on its
#     keeper's next tick), and on one SQLite node for comparison.
#  3. database bytes per job, PostgreSQL (sum of pg_total_relation_size over the schema's
#     tables: heap, TOAST, indexes) against SQLite (page_count x page_size), both as they are
#     after the run and compacted (VACUUM FULL / VACUUM), for FULL jobs with their whole
#     records and for study jobs (summary and indicators only, what a 100 000-job study
#     stores).
# Usage: bench/cluster.sh [BIN] [JOBS] [TINY] [LAT] [STUDY] [FULL]
#        (defaults: build/release/drivetrain 60 600 20 200 20); BENCH_PARTS="1 2 3"
set -eu
cd "$(dirname "$0")/.."
BIN=${1:-build/release/drivetrain}
JOBS=${2:-60}
TINY=${3:-600}
LAT=${4:-20}
STUDY=${5:-200}
FULL=${6:-20}
PARTS=${BENCH_PARTS:-1 2 3}   # which of the three (e.g. BENCH_PARTS="2 3")
part() { case " $PARTS " in *" $1 "*) return 0 ;; esac; return 1; }
if [ ! -x "$BIN" ]; then
  cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build build/release -j 2 --target drivetrain >/dev/null
fi
work=$(mktemp -d /tmp/dt-bench-cluster-XXXXXX)
chmod 755 "$work"
pids=""
cleanup() {
  for p in $pids; do kill -9 "$p" 2>/dev/null || true; done
  sh scripts/pg-cluster.sh stop "$work/pg" >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
. "$(dirname "$0")/../tests/lib/serve.sh"
hz=$(getconf CLK_TCK)
cpu() { awk '{print $14 + $15}' "/proc/$1/stat"; }   # utime + stime, ticks
echo "== bench/cluster.sh $(date -u +%Y-%m-%dT%H:%MZ), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"

PG_EXTRA_CONF="fsync = on
synchronous_commit = on
full_page_writes = on" sh scripts/pg-cluster.sh start "$work/pg" >"$work/url"
base_url=$(cat "$work/url")
# postgresql://drivetrain:drivetrain@/drivetrain?host=...: a database per run
db_url() { echo "$base_url" | sed "s#@/drivetrain?#@/$1?#"; }
q() { psql "$(db_url "$1")" -X -q -At -v ON_ERROR_STOP=1 -c "$2"; }
newdb() { q drivetrain "CREATE DATABASE $1" >/dev/null; }

start_node() {   # NAME DB-URL-or-path [flags]: sets port_NAME, pid_NAME (own variables _x)
  _n=$1 _db=$2; shift 2
  : >"$work/$_n.log"
  _rc=0
  SERVE_TRIES=600 serve_spawn "$work/$_n.log" "$work/$_n.port" "$BIN" serve --listen 127.0.0.1:0 \
    --db "$_db" --node-id "$_n" --workers 1 --queue-size 100000 "$@" || _rc=$?
  eval "pid_$_n=$serve_pid"
  pids="$pids $serve_pid"
  [ $_rc = 0 ] || { cat "$work/$_n.log"; echo "node $_n did not start"; exit 1; }
  eval "port_$_n=$serve_port"
}
stop_node() { eval "_p=\$pid_$1"; kill -TERM "$_p"; wait "$_p" || true; }
# submit N BODY-PREFIX PORTS...: N jobs, round-robin over the ports, one curl, 8 at a time;
# BODY-PREFIX is a job body up to the noise seed (each job its own: no reuse).
submit() {
  _sn=$1 _pre=$2; shift 2
  : >"$work/cfg"
  _i=1
  while [ $_i -le "$_sn" ]; do
    _k=$(( (_i - 1) % $# + 1 ))
    eval "_p=\${$_k}"
    [ $_i = 1 ] || echo next >>"$work/cfg"
    printf '%s\n' "url = \"http://127.0.0.1:$_p/v1/jobs\"" 'header = "Content-Type: application/json"' \
      "data = \"$(echo "$_pre$_i}}}" | sed 's/"/\\"/g')\"" 'output = "/dev/null"' 'write-out = "%{http_code}\n"' >>"$work/cfg"
    _i=$((_i + 1))
  done
  curl -s --no-progress-meter -Z --parallel-max 8 -K "$work/cfg" >"$work/codes" || true
  bad=$(grep -cvx 202 "$work/codes" || true)
  [ "$bad" = 0 ] || echo "   ($bad POSTs not 202: $(sort "$work/codes" | uniq -c | tr -s ' \n' ' '))"
}
wait_idle() {   # DB
  while [ "$(q "$1" "SELECT count(*) FROM jobs WHERE state IN ('queued', 'running')")" != 0 ]; do sleep 0.2; done
}
FULLJOB='{"output":{"duration":1,"discard":0.5,"noise":{"snr_db":30,"seed":'
# A study of N+1 jobs: N depths of the default local job and the baseline.
study_body() { printf '{"base":{"scenario":"local"},"factors":[{"path":"params.defects.local.depth","from":0,"to":0.5,"count":%d}],"label":"bench"}' "$1"; }
TINYJOB='{"output":{"duration":0.002,"discard":0,"sample_rate":1000,"noise":{"snr_db":40,"seed":'

# ---- 1. throughput -------------------------------------------------------------------------
if part 1; then
echo "== throughput: nodes of 1 worker on one PostgreSQL (fresh database each)"
printf '   %-26s %6s %8s %10s %7s %12s\n' "" nodes jobs "wall s" "jobs/s" "node CPU/job"
for kind in cpu tiny; do
  for k in 1 2 3; do
    db=tp_${kind}_$k
    newdb "$db"
    ports=""
    for n in $(echo a b c | cut -d' ' -f1-$k); do start_node "$n$k$kind" "$(db_url "$db")"; eval "ports=\"\$ports \$port_$n$k$kind\""; done
    c0=0; for n in $(echo a b c | cut -d' ' -f1-$k); do eval "c0=\$((c0 + \$(cpu \$pid_$n$k$kind)))"; done
    lsn0=$(q "$db" "SELECT pg_current_wal_lsn()")
    if [ $kind = cpu ]; then
      m=$JOBS
      eval "p1=\$port_a$k$kind"
      curl -s -H 'Content-Type: application/json' --data-binary "$(study_body $((JOBS - 1)))" \
        "http://127.0.0.1:$p1/v1/studies" >/dev/null
    else
      m=$TINY
      # shellcheck disable=SC2086
      submit "$m" "$TINYJOB" $ports
    fi
    wait_idle "$db"
    c1=0; for n in $(echo a b c | cut -d' ' -f1-$k); do eval "c1=\$((c1 + \$(cpu \$pid_$n$k$kind)))"; done
    r=$(q "$db" "SELECT count(*), extract(epoch FROM max(finished_at::timestamptz) - min(started_at::timestamptz)) FROM jobs WHERE state = 'succeeded'")
    ok=${r%%|*} wall=${r#*|}
    rate=$(awk -v n="$ok" -v w="$wall" 'BEGIN { printf "%.2f", n / w }')
    eval "rate_${kind}_$k=$rate"
    label="study job (~0.25 s CPU)"; [ $kind = cpu ] || label="tiny job (5 ms)"
    printf '   %-26s %6d %8d %10.2f %7.2f %10.3f s\n' "$label" "$k" "$ok" "$wall" "$rate" \
      "$(awk -v a="$c0" -v b="$c1" -v h="$hz" -v n="$ok" 'BEGIN { print (b - a) / h / n }')"
    [ "$ok" = "$m" ] || echo "   ($((m - ok)) of $m jobs did not succeed)"
    q "$db" "SELECT node || ' ' || count(*) FROM jobs GROUP BY node ORDER BY node" | tr '\n' ' ' | sed 's/^/     by node: /'; echo
    wal=$(q "$db" "SELECT pg_wal_lsn_diff(pg_current_wal_lsn(), '$lsn0')")
    for n in $(echo a b c | cut -d' ' -f1-$k); do stop_node "$n$k$kind"; done
    sleep 0.6                      # the nodes' backends report their counters as they exit
    xc=$(q "$db" "SELECT xact_commit FROM pg_stat_database WHERE datname = '$db'")
    echo "     the database per job: $(awk -v w="$wal" -v n="$ok" 'BEGIN { printf "%.1f kB of WAL", w / n / 1000 }'), $(awk -v x="$xc" -v n="$ok" 'BEGIN { printf "%.1f", x / n }') commits (all of the run's: claims, progress, results, heartbeats, the bench's own polls)"
  done
  eval "r1=\$rate_${kind}_1 r2=\$rate_${kind}_2 r3=\$rate_${kind}_3"
  echo "   $kind: 2 nodes / 1 = $(awk -v a="$r1" -v b="$r2" 'BEGIN { printf "%.2f", b / a }')x, 3 nodes / 1 = $(awk -v a="$r1" -v b="$r3" 'BEGIN { printf "%.2f", b / a }')x"
done

fi

# ---- 2. claim latency ----------------------------------------------------------------------
latency() {   # LABEL PORT BUSY-JOB SQL-RUNNER...: LAT jobs one at a time (with BUSY-JOB
  # not "-": only while that job still runs, and only those the other node claimed)
  label=$1 port=$2 busy=$3; shift 3
  : >"$work/lat"
  i=1
  while [ $i -le "$LAT" ]; do
    if [ "$busy" != - ] && [ "$("$@" "SELECT state FROM jobs WHERE id = '$busy'")" != running ]; then break; fi
    id=$(curl -s -H 'Content-Type: application/json' --data-binary "$TINYJOB$((100000 + i))}}}" \
         "http://127.0.0.1:$port/v1/jobs" | sed -n 's/^{"id":"\([0-9a-f]*\)".*/\1/p')
    [ -n "$id" ] || { echo "   POST to port $port failed"; exit 1; }
    until [ "$("$@" "SELECT state FROM jobs WHERE id = '$id'")" = succeeded ]; do sleep 0.05; done
    if [ "$busy" = - ] || [ "$("$@" "SELECT node FROM jobs WHERE id = '$id'")" != "$(cat "$work/busy.node")" ]; then
      "$@" "SELECT started_at, created_at FROM jobs WHERE id = '$id'" >>"$work/lat"
    fi
    sleep 0.3                      # idle again (PostgreSQL: the workers back to polling)
    i=$((i + 1))
  done
  # RFC 3339 UTC with ms: the seconds of the day suffice (one run does not cross midnight)
  awk -F'|' 'function s(t) { split(substr(t, 12, 12), a, ":"); return a[1] * 3600 + a[2] * 60 + a[3] }
    { printf "%.1f\n", (s($1) - s($2)) * 1000 }' "$work/lat" | sort -n >"$work/lat.ms"
  awk -v L="$label" '{ d[NR] = $1 } END {
      printf "   %-34s median %6.1f ms, p90 %6.1f ms, max %6.1f ms (%d jobs)\n", L, d[int((NR + 1) / 2)], d[int(NR * 0.9 + 0.5)], d[NR], NR }' "$work/lat.ms"
}
if part 2; then
echo "== claim latency: POST to started (store timestamps), one job at a time"
newdb lat
start_node la "$(db_url lat)" --max-duration 100
start_node lb "$(db_url lat)" --max-duration 100
latency "PostgreSQL, posted to an idle node" "$port_la" - q lat
# lb busy with one long job (100 s simulated, the most a job may ask: half a minute of CPU or
# more): what is posted to it, la claims from the store.
lid=$(curl -s -H 'Content-Type: application/json' \
  --data-binary '{"scenario":"local","output":{"duration":100,"discard":99.9},"label":"busy"}' \
  "http://127.0.0.1:$port_lb/v1/jobs" | sed -n 's/^{"id":"\([0-9a-f]*\)".*/\1/p')
[ -n "$lid" ] || { echo "   the long job was refused"; exit 1; }
until [ -n "$(q lat "SELECT node FROM jobs WHERE id = '$lid' AND state = 'running'")" ]; do sleep 0.05; done
q lat "SELECT node FROM jobs WHERE id = '$lid'" >"$work/busy.node"
if [ "$(cat "$work/busy.node")" = lb ]; then bport=$port_lb; else bport=$port_la; fi
latency "PostgreSQL, posted to a busy node" "$bport" "$lid" q lat
curl -s -X POST "http://127.0.0.1:$port_lb/v1/jobs/$lid/cancel" >/dev/null
stop_node la; stop_node lb
start_node ls "$work/sqlite/lat.db"
latency "SQLite, 1 node (in-process queue)" "$port_ls" - sqlite3 "$work/sqlite/lat.db"
stop_node ls
fi

# ---- 3. bytes per job ----------------------------------------------------------------------
pg_bytes() { q "$1" "SELECT sum(pg_total_relation_size(c.oid)) FROM pg_class c JOIN pg_namespace s ON s.oid = c.relnamespace WHERE s.nspname = 'public' AND c.relkind = 'r'"; }
sq_bytes() { sqlite3 "$1" "SELECT page_count * page_size FROM pragma_page_count(), pragma_page_size()"; }
if part 3; then
echo "== database bytes per job"
# empty schemas (a node started once on each) as the zero
newdb empty; start_node e1 "$(db_url empty)"; stop_node e1
pg0=$(pg_bytes empty)
start_node e2 "$work/sqlite/empty.db"; stop_node e2
sq0=$(sq_bytes "$work/sqlite/empty.db")
# full-result jobs (1 s simulated, 0.5 s of it kept at 20 kHz), on one node of each
wait_idle_sq() { while [ "$(sqlite3 "$1" "SELECT count(*) FROM jobs WHERE state IN ('queued', 'running')")" != 0 ]; do sleep 0.2; done; }
newdb fulljobs
start_node p1 "$(db_url fulljobs)"
submit "$FULL" "$FULLJOB" "$port_p1"
wait_idle fulljobs
stop_node p1
start_node s1 "$work/sqlite/full.db"
submit "$FULL" "$FULLJOB" "$port_s1"
wait_idle_sq "$work/sqlite/full.db"
stop_node s1
# study jobs: STUDY points of the default local job (plus the baseline), on both
newdb study
start_node st1 "$(db_url study)"; start_node st2 "$(db_url study)"
curl -s -H 'Content-Type: application/json' --data-binary "$(study_body "$STUDY")" "http://127.0.0.1:$port_st1/v1/studies" >/dev/null
wait_idle study
stop_node st1; stop_node st2
start_node ss "$work/sqlite/study.db" --workers 2
curl -s -H 'Content-Type: application/json' --data-binary "$(study_body "$STUDY")" "http://127.0.0.1:$port_ss/v1/studies" >/dev/null
wait_idle_sq "$work/sqlite/study.db"
stop_node ss
printf '   %-30s %14s %14s %16s %16s\n' "" "PG as is" "PG compacted" "SQLite as is" "SQLite compacted"
for what in full study; do
  if [ $what = full ]; then pdb=fulljobs sdb="$work/sqlite/full.db" label="full-result job (0.5 s at 20 kHz)"
  else pdb=study sdb="$work/sqlite/study.db" label="study job (summary only)"; fi
  pn=$(q $pdb "SELECT count(*) FROM jobs") sn=$(sqlite3 "$sdb" "SELECT count(*) FROM jobs")
  p1=$(pg_bytes $pdb) s1=$(sq_bytes "$sdb")
  sh scripts/pg-cluster.sh psql "$work/pg" -d $pdb -X -q -c "VACUUM FULL" >/dev/null; sqlite3 "$sdb" "VACUUM"
  p2=$(pg_bytes $pdb) s2=$(sq_bytes "$sdb")
  awk -v l="$label" -v pn="$pn" -v sn="$sn" -v p0="$pg0" -v s0="$sq0" -v p1="$p1" -v p2="$p2" -v s1="$s1" -v s2="$s2" 'BEGIN {
    printf "   %-30s %11.1f kB %11.1f kB %13.1f kB %13.1f kB   (%d / %d jobs; PG / SQLite compacted %.2fx)\n", l,
      (p1 - p0) / pn / 1000, (p2 - p0) / pn / 1000, (s1 - s0) / sn / 1000, (s2 - s0) / sn / 1000, pn, sn,
      (p2 - p0) / pn / ((s2 - s0) / sn) }'
done
q study "SELECT c.relname || ' ' || pg_total_relation_size(c.oid) FROM pg_class c JOIN pg_namespace s ON s.oid = c.relnamespace WHERE s.nspname = 'public' AND c.relkind = 'r' ORDER BY 1" |
  tr '\n' ' ' | sed 's/^/   study database by table (bytes, compacted): /'; echo
fi
echo "== done, load $(cut -d' ' -f1-3 /proc/loadavg)"
