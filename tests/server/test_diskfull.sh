#!/bin/sh
# Storage faults: the database on a small tmpfs that the test fills up. A job accepted before
# the disk filled must not fail: its results wait in memory and go in once there is space;
# meanwhile /healthz answers 503 and new jobs 507 (problem+json); work resumes by itself.
# A stop while results wait leaves the job for the next start, which runs it again.
# The tmpfs lives in a private mount namespace (unshare -m), so the machine's own mounts are
# never touched; needs root (mount) — elsewhere the test is skipped (77) with the reason.
#   test_diskfull.sh DRIVETRAIN_BINARY
set -eu
bin=$1
if [ "${DT_IN_NS:-}" != 1 ]; then
  if [ "$(id -u)" != 0 ] || ! unshare -m --propagation private true 2>/dev/null; then
    echo "SKIP: needs root and a private mount namespace (unshare -m) for its tmpfs"
    exit 77
  fi
  exec env DT_IN_NS=1 unshare -m --propagation private sh "$0" "$@"
fi
work=$(mktemp -d /tmp/dt-diskfull-XXXXXX)
mount -t tmpfs -o size=24m tmpfs "$work"
portf=$work.port # off the tmpfs: the start contract is written on a disk with room
serve_db=$work/db/test.db serve_flags=
. "$(dirname "$0")/diskfull_lib.sh"
fail() { echo "FAIL: $*"; [ -f "$work/log" ] && grep -v "GET /healthz" "$work/log" | tail -25; exit 1; }
cleanup() {
  [ -n "$pid" ] && kill -9 "$pid" 2>/dev/null || true
  umount "$work" 2>/dev/null || true
  rmdir "$work" 2>/dev/null || true
  rm -f "$portf"
}
trap cleanup EXIT
trap 'exit 1' INT TERM

# Fills the tmpfs, then frees about 256 KiB: enough for a job's row, not for its results.
fill() {
  dd if=/dev/zero of="$work/filler" bs=64k 2>/dev/null || true
  size=$(stat -c %s "$work/filler")
  truncate -s $((size - 262144)) "$work/filler"
}
JOB='{"scenario":"local","output":{"duration":0.5,"discard":0.1}}'
# Larger than any transaction before it, so that it cannot fit in the WAL file's old room.
BIGJOB='{"scenario":"local","output":{"duration":1.2,"discard":0.1}}'

start
wait_for "/healthz" 10 health_is 200
fill
r=$(post "$JOB")
[ "${r%% *}" = 202 ] || fail "a job while there is room for its row: $r ($(cat "$work/out"))"
a=$(job_id)
wait_for "the storage fault on /healthz" 30 health_is 503
curl -s "$base/healthz" | grep -q 'storage full' || fail "/healthz does not say why"
r=$(post "$JOB")
[ "${r%% *}" = 507 ] || fail "a new job while the disk is full: $r, want 507"
case "$r" in *application/problem+json*) ;; *) fail "507 is not problem+json: $r" ;; esac
grep -q 'storage is full' "$work/out" || fail "the 507 does not say why: $(cat "$work/out")"
[ "$(state_of "$a")" = running ] || fail "job $a is $(state_of "$a") while its results wait"
grep -q "job $a: no space to store the results; holding them" "$work/log" ||
  fail "the log does not say the results are held"

rm -f "$work/filler"
wait_for "job $a to succeed once there is space" 20 state_is "$a" succeeded
wait_for "/healthz back to 200" 10 health_is 200
[ "$(curl -s -o /dev/null -w '%{http_code}' "$base/v1/jobs/$a/spectra/dte")" = 200 ] ||
  fail "the results of $a are not served"
r=$(post "$JOB")
[ "${r%% *}" = 202 ] || fail "a new job after the fault: $r"
b=$(job_id)
wait_for "job $b" 30 state_is "$b" succeeded

# A stop while results wait: the job is left for the next start, which runs it again.
fill
r=$(post "$BIGJOB")
[ "${r%% *}" = 202 ] || fail "a job before the stop: $r"
c=$(job_id)
wait_for "the storage fault before the stop" 30 health_is 503
kill -TERM "$pid"
wait "$pid" || fail "the server did not stop cleanly (status $?) while results waited"
pid=
rm -f "$work/filler"
start
wait_for "job $c after the restart" 30 state_is "$c" succeeded
attempts=$(sqlite3 "$work/db/test.db" "SELECT attempts FROM jobs WHERE id = '$c'" 2>/dev/null ||
           echo '?')
echo "job $c succeeded after the restart (attempts: $attempts)"
for j in "$a" "$b" "$c"; do
  n=$(sqlite3 "$work/db/test.db" "SELECT count(*) FROM jobs WHERE id = '$j' AND state = 'succeeded'")
  [ "$n" = 1 ] || fail "job $j: $n succeeded rows"
done
kill -TERM "$pid"
wait "$pid" || true
pid=
echo "test_diskfull: passed"
