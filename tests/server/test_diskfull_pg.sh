#!/bin/sh
# Storage faults on PostgreSQL (issue 14): the server's database lives in a tablespace on a
# small tmpfs (its WAL and catalogs stay on the cluster's own disk, as an operator would put
# a full data volume), filled up through the server with jobs. A job accepted before the
# space ran out must not fail: its results are held and retried; meanwhile /healthz answers
# 503 and new jobs 507 (problem+json); once space is back (a filler file on the tmpfs
# removed) every accepted job succeeds, exactly once, and /healthz is 200 again.
# DT_DISKFULL_LEASE: the server's --lease (default 3600: no rescue of lapsed leases runs
# during the test; 3: one every second, beside the fault).
# The tmpfs lives in a private mount namespace (unshare -m) and the cluster is started inside
# it (scripts/pg-cluster.sh), so the machine's own mounts are never touched; needs root
# (mount, the postgres user) and Debian's postgresql-15 — elsewhere skipped (77) with why.
#   test_diskfull_pg.sh DRIVETRAIN_BINARY
set -eu
bin=$1
top=$(cd "$(dirname "$0")/../.." && pwd)
pgsh=$top/scripts/pg-cluster.sh
if [ "${DT_IN_NS:-}" != 1 ]; then
  if [ "$(id -u)" != 0 ] || ! unshare -m --propagation private true 2>/dev/null; then
    echo "SKIP: needs root and a private mount namespace (unshare -m) for its tmpfs"
    exit 77
  fi
  if [ ! -x /usr/lib/postgresql/15/bin/initdb ] || ! id postgres >/dev/null 2>&1; then
    echo "SKIP: needs Debian's postgresql-15 (scripts/install-deps.sh)"
    exit 77
  fi
  exec env DT_IN_NS=1 unshare -m --propagation private sh "$0" "$@"
fi
work=$(mktemp -d /tmp/dt-diskfull-pg-XXXXXX)
chmod 711 "$work" # the postgres user reaches the tablespace below it
mkdir "$work/ts"
pid=
fail() {
  echo "FAIL: $*"
  [ -f "$work/log" ] && grep -v "GET /healthz" "$work/log" | tail -25
  [ -f "$work/cluster/server.log" ] && tail -5 "$work/cluster/server.log"
  exit 1
}
cleanup() {
  [ -n "$pid" ] && kill -9 "$pid" 2>/dev/null || true
  sh "$pgsh" stop "$work/cluster" >/dev/null 2>&1 || true
  umount "$work/ts" 2>/dev/null || true
  rm -rf "$work" 2>/dev/null || true
}
trap cleanup EXIT
trap 'exit 1' INT TERM

mount -t tmpfs -o size=24m,mode=0700 tmpfs "$work/ts"
chown postgres: "$work/ts"
runuser -u postgres -- mkdir "$work/ts/pg"
url=$(sh "$pgsh" start "$work/cluster") || fail "the cluster did not start"
sh "$pgsh" psql "$work/cluster" -d postgres -qAt -v ON_ERROR_STOP=1 \
  -c "CREATE TABLESPACE small LOCATION '$work/ts/pg'" \
  -c "CREATE DATABASE dtfull OWNER drivetrain TABLESPACE small" >/dev/null ||
  fail "could not make the tablespace and the database"
db="$url&dbname=dtfull"
sql() { psql "$db" -qAt -c "$1"; }
portf=$work/port serve_db=$db serve_flags="--lease ${DT_DISKFULL_LEASE:-3600}"
. "$top/tests/server/diskfull_lib.sh"

ended_or_full() {
  s=$(state_of "$1")
  [ "$s" = succeeded ] || [ "$s" = failed ] || [ "$(health)" = 503 ]
}
JOB='{"scenario":"local","output":{"duration":0.5,"discard":0.1}}'
# Job n of the filling: its own physics (a duration of its own), so that its results are
# stored, not reused from an identical job's.
job_n() { printf '{"scenario":"local","output":{"duration":0.%03d,"discard":0.1}}' $((500 + $1)); }

start
wait_for "/healthz" 10 health_is 200
# One job with room to spare: how much room a job's results take here.
used_kib() { df -k "$work/ts" | awk 'NR == 2 { print $3 }'; }
used0=$(used_kib)
r=$(post "$JOB")
[ "${r%% *}" = 202 ] || fail "the first job: $r ($(cat "$work/out"))"
first=$(job_id)
wait_for "job $first" 60 state_is "$first" succeeded
accepted=$first
job_kib=$(($(used_kib) - used0))
echo "one job's row and results: $job_kib KiB in the tablespace"
# The tmpfs filled but for room for about two and a half such jobs: the jobs that follow
# fill it.
dd if=/dev/zero of="$work/ts/filler" bs=64k 2>/dev/null || true
size=$(stat -c %s "$work/ts/filler")
truncate -s $((size - job_kib * 1024 * 5 / 2)) "$work/ts/filler"
held=
n=0
while [ $n -lt 100 ]; do
  n=$((n + 1))
  r=$(post "$(job_n $n)")
  case ${r%% *} in
    202) j=$(job_id); accepted="$accepted $j" ;;
    507) held=$j; break ;; # the fault, seen by the insert: the job before holds its results
    *) fail "job $n while filling: $r ($(cat "$work/out"))" ;;
  esac
  wait_for "job $j to end or the storage to fill" 60 ended_or_full "$j"
  [ "$(state_of "$j")" = failed ] && fail "job $j failed while the storage filled"
  if health_is 503; then held=$j; break; fi
done
[ -n "$held" ] || fail "100 jobs did not fill the tablespace (or no fault was reported)"
[ "$(state_of "$held")" = succeeded ] && fail "job $held succeeded: the fault came before it"
wait_for "/healthz 503" 10 health_is 503
echo "the tablespace filled at job $n ($(df -k "$work/ts" | awk 'NR == 2 { print $4 }') KiB free)"
curl -s "$base/healthz" | grep -q 'storage full' || fail "/healthz does not say why"
r=$(post "$JOB")
[ "${r%% *}" = 507 ] || fail "a new job while the storage is full: $r, want 507"
case "$r" in *application/problem+json*) ;; *) fail "507 is not problem+json: $r" ;; esac
grep -q 'storage is full' "$work/out" || fail "the 507 does not say why: $(cat "$work/out")"
s=$(state_of "$held")
[ "$s" = running ] || [ "$s" = queued ] || fail "job $held is $s while its results wait"
# (the flag is up a moment before the worker logs why)
held_logged() { grep -q "job $held: no space to store the results; holding them" "$work/log"; }
wait_for "the log to say the results of $held are held" 10 held_logged
# Three seconds still full: held results retried every second, the heartbeat's writes
# (and with a short lease the rescue of lapsed leases, every lease/3 s) go in beside the
# point: the fault stays reported throughout and new jobs still get 507.
i=0
while [ $i -lt 30 ]; do
  health_is 503 ||
    fail "/healthz $(health) while the storage is still full ($(grep -c 'writable again' \
          "$work/log") 'storage writable again' in the log)"
  i=$((i + 1)); sleep 0.1
done
s=$(state_of "$held")
[ "$s" = running ] || [ "$s" = queued ] || fail "job $held is $s after retries while full"
r=$(post "$JOB")
[ "${r%% *}" = 507 ] || fail "a new job after 3 s still full: $r, want 507"

rm -f "$work/ts/filler"
for j in $accepted; do
  wait_for "job $j to succeed once there is space" 60 state_is "$j" succeeded
done
wait_for "/healthz back to 200" 10 health_is 200
[ "$(curl -s -o /dev/null -w '%{http_code}' "$base/v1/jobs/$held/spectra/dte")" = 200 ] ||
  fail "the results of $held are not served"
r=$(post "$JOB")
[ "${r%% *}" = 202 ] || fail "a new job after the fault: $r"
b=$(job_id)
wait_for "job $b" 60 state_is "$b" succeeded
accepted="$accepted $b"
# Counted in the store: each accepted job succeeded exactly once, and nothing else is there.
total=0
for j in $accepted; do
  c=$(sql "SELECT count(*) FROM jobs WHERE id = '$j' AND state = 'succeeded'")
  [ "$c" = 1 ] || fail "job $j: $c succeeded rows"
  total=$((total + 1))
done
[ "$(sql "SELECT count(*) FROM jobs")" = "$total" ] ||
  fail "the store has other jobs than the $total accepted"
echo "held job $held: attempts $(sql "SELECT attempts FROM jobs WHERE id = '$held'")"
kill -TERM "$pid"
wait "$pid" || fail "the server did not stop cleanly (status $?)"
pid=
echo "test_diskfull_pg: passed ($total jobs accepted, all succeeded once)"
