#!/bin/sh
# The start contract of `drivetrain serve --port-file FILE` (and DRIVETRAIN_PORT_FILE):
#  - once it listens FILE holds one line, the bound port: digits and a newline, nothing else;
#    /healthz answers there, and it is the port of the "listening on" log line;
#  - no temporary file is left beside it; a clean stop (SIGTERM) exits 0 and removes FILE;
#  - the variable works alone, and the flag wins over it;
#  - FILE in a folder that does not exist: exit 1, a message naming FILE, nothing listens.
#   test_port_file.sh DRIVETRAIN
set -eu
bin=$1
work=$(mktemp -d /tmp/dt-portfile-XXXXXX)
pid=
trap '[ -n "$pid" ] && kill -9 "$pid" 2>/dev/null; rm -rf "$work"' EXIT
status=0
fail() { echo "FAIL: $*"; status=1; }
# up FILE: waits until FILE exists (the daemon is $pid); 1 when the daemon exited first
up() {
  i=0
  until [ -e "$1" ]; do
    kill -0 "$pid" 2>/dev/null || return 1
    i=$((i + 1)); [ $i -lt 1200 ] || return 1
    sleep 0.05
  done
}
stop_clean() {   # FILE: SIGTERM, exit 0, FILE gone
  kill -TERM "$pid"
  rc=0; wait "$pid" || rc=$?
  pid=
  [ $rc = 0 ] || fail "exit status $rc after SIGTERM"
  [ ! -e "$1" ] || fail "$1 is left after a clean stop"
}

# 1. the flag
mkdir "$work/a"
"$bin" serve --listen 127.0.0.1:0 --db "$work/a/db" --workers 1 --grace 0 \
  --port-file "$work/a/port" 2>"$work/a/log" &
pid=$!
up "$work/a/port" || { cat "$work/a/log"; echo "FAIL: no port file"; exit 1; }
grep -Eqx '[0-9]+' "$work/a/port" && [ "$(wc -l <"$work/a/port")" = 1 ] &&
  [ "$(tail -c 1 "$work/a/port" | od -An -c | tr -d ' ')" = '\n' ] ||
  fail "the port file is not one line of digits: $(od -c "$work/a/port")"
port=$(cat "$work/a/port")
[ "$(curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:$port/healthz")" = 200 ] ||
  fail "no /healthz on the port of the file ($port)"
grep -qx "listening on 127.0.0.1:$port" "$work/a/log" ||
  fail "the log's listening line names another port than $port: $(grep listening "$work/a/log")"
left=$(ls "$work/a" | grep -v -e '^db' -e '^log$' -e '^port$' || true)
[ -z "$left" ] || fail "files left beside the port file: $left"
stop_clean "$work/a/port"

# 2. the variable alone, then the flag over it
mkdir "$work/b"
DRIVETRAIN_PORT_FILE=$work/b/env.port "$bin" serve --listen 127.0.0.1:0 --db "$work/b/db" \
  --workers 1 --grace 0 2>"$work/b/log" &
pid=$!
up "$work/b/env.port" || fail "DRIVETRAIN_PORT_FILE: no port file"
stop_clean "$work/b/env.port"
DRIVETRAIN_PORT_FILE=$work/b/env.port "$bin" serve --listen 127.0.0.1:0 --db "$work/b/db" \
  --workers 1 --grace 0 --port-file "$work/b/flag.port" 2>"$work/b/log" &
pid=$!
up "$work/b/flag.port" || fail "--port-file over DRIVETRAIN_PORT_FILE: no port file"
[ ! -e "$work/b/env.port" ] || fail "the variable's file was written though the flag names another"
stop_clean "$work/b/flag.port"

# 3. a folder that does not exist
rc=0
"$bin" serve --listen 127.0.0.1:0 --db "$work/c.db" --workers 1 --grace 0 \
  --port-file "$work/nowhere/port" 2>"$work/c.log" || rc=$?
[ $rc = 1 ] || fail "a port file in a missing folder: exit $rc, not 1"
grep -q "cannot write the port to $work/nowhere/port" "$work/c.log" ||
  fail "no message naming the port file: $(tail -3 "$work/c.log")"
[ $status = 0 ] && echo "port file: one line, removed at a clean stop, flag over variable," \
  "refused where it cannot be written"
exit $status
