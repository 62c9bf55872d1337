# Sourced by test_diskfull.sh (SQLite on a small tmpfs) and test_diskfull_pg.sh (a PostgreSQL
# tablespace on one): the daemon's start and the HTTP steps both scripts take. The caller sets
# $bin, $work (the log and the last answer go there), $portf (the port file: off the full
# disk), fail() and, before start, $serve_db and $serve_flags (more serve flags, split on blanks).
. "$(dirname "$0")/../lib/serve.sh"
pid=
# start: `drivetrain serve` on $serve_db, one worker, grace 1; sets pid, port, base. Waits for
# the port file only (a full disk's /healthz may say 503).
start() {
  : >"$work/log"
  rc=0
  # shellcheck disable=SC2086
  SERVE_HEALTHZ=no SERVE_TRIES=400 serve_spawn "$work/log" "$portf" "$bin" serve \
    --listen 127.0.0.1:0 --db "$serve_db" --workers 1 --grace 1 ${serve_flags:-} || rc=$?
  pid=$serve_pid
  [ $rc = 0 ] || { [ $rc = 124 ] && fail "the server did not start"
                   fail "the server exited at start"; }
  port=$serve_port
  base=$serve_url
}
# post BODY -> "STATUS CONTENT-TYPE", the body in $work/out
post() {
  curl -s -o "$work/out" -w '%{http_code} %{content_type}' -H 'Content-Type: application/json' \
    --data "$1" "$base/v1/jobs"
}
job_id() { sed -n 's/.*"id":"\([0-9a-f]*\)".*/\1/p' "$work/out" | head -1; }
state_of() { curl -s "$base/v1/jobs/$1" | sed -n 's/.*"state":"\([a-z]*\)".*/\1/p' | head -1; }
# wait_for WHAT SECONDS COMMAND...: until COMMAND succeeds
wait_for() {
  what=$1 secs=$2; shift 2
  i=0
  until "$@"; do
    i=$((i + 1)); [ $i -gt $((secs * 10)) ] && fail "timed out waiting for $what"
    sleep 0.1
  done
}
health() { curl -s -o /dev/null -w '%{http_code}' "$base/healthz"; }
health_is() { [ "$(health)" = "$1" ]; }
state_is() { [ "$(state_of "$1")" = "$2" ]; }
