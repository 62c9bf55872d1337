#!/bin/sh
# The API suite in black-box mode against a natively started server: the path docker/test.sh
# takes against the container (BASE_URL, TOKEN, SERVER_RESTART), with the container's start
# script (docker/entrypoint.sh) and its variables, minus Docker. So the black-box mode and
# the restart hook are exercised on every machine, not only where there is an engine.
#   blackbox.sh DRIVETRAIN_BINARY TEST_SERVER_BINARY [STEP]
# The server starts on 127.0.0.1:0; its port is read from its --port-file (tests/lib/serve.sh)
# and kept for the restarts (SERVER_RESTART: kill -9, start again on the same database and
# port, wait for /healthz).
# DT_BLACKBOX_DB=postgresql: the server's database is a fresh one on the PostgreSQL cluster
# of DRIVETRAIN_TEST_PG (pg-cluster.sh exec sets it), dropped at the end; else an SQLite file.
set -eu
bin=$1 suite=$2
top=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d /tmp/dt-blackbox-XXXXXX)
db=$work/var/test.db
pgdb=
if [ "${DT_BLACKBOX_DB:-sqlite}" = postgresql ]; then
  if [ -z "${DRIVETRAIN_TEST_PG:-}" ]; then
    echo "blackbox.sh: DT_BLACKBOX_DB=postgresql needs DRIVETRAIN_TEST_PG" >&2; exit 1
  fi
  pgdb=dt_blackbox_$$
  psql "$DRIVETRAIN_TEST_PG" -qAt -v ON_ERROR_STOP=1 -c "DROP DATABASE IF EXISTS $pgdb" \
    -c "CREATE DATABASE $pgdb" >/dev/null
  case $DRIVETRAIN_TEST_PG in
    *\?*) db="$DRIVETRAIN_TEST_PG&dbname=$pgdb" ;;
    *) db="$DRIVETRAIN_TEST_PG?dbname=$pgdb" ;;
  esac
  echo "blackbox.sh: the server's database is $pgdb on $DRIVETRAIN_TEST_PG" | sed 's/:[^:@/]*@/@/'
fi
echo "tok-blackbox-$$" >"$work/token"
cat >"$work/start.sh" <<EOS
#!/bin/sh
# Starts the server through docker/entrypoint.sh; waits until it listens and /healthz is 200.
set -eu
. '$top/tests/lib/serve.sh'
: >'$work/log.new'
rc=0
serve_spawn '$work/log.new' '$work/port.file' env DRIVETRAIN_BIN='$bin' \\
  DRIVETRAIN_LISTEN="127.0.0.1:\${1:-0}" DRIVETRAIN_DB='$db' \\
  DRIVETRAIN_TOKEN_FILE='$work/token' DRIVETRAIN_WORKERS=2 DRIVETRAIN_GRACE=1 \\
  /bin/sh '$top/docker/entrypoint.sh' || rc=\$?
echo "\$serve_pid" >'$work/pid'
if [ \$rc != 0 ]; then cat '$work/log.new' >&2; exit 1; fi
cat '$work/log.new' >>'$work/log'
echo "\$serve_port" >'$work/port'
EOS
cat >"$work/restart.sh" <<EOS
#!/bin/sh
set -eu
pid=\$(cat '$work/pid')
kill -9 "\$pid"
while kill -0 "\$pid" 2>/dev/null; do sleep 0.05; done
exec /bin/sh '$work/start.sh' "\$(cat '$work/port')"
EOS
# Whatever happens, no server is left running.
trap 'kill -9 "$(cat "$work/pid" 2>/dev/null)" 2>/dev/null || true' EXIT
/bin/sh "$work/start.sh"
status=0
BASE_URL="http://127.0.0.1:$(cat "$work/port")" TOKEN="$(cat "$work/token")" \
SERVER_RESTART="/bin/sh $work/restart.sh" DRIVETRAIN_BIN="$bin" "$suite" ${3:+"$3"} || status=1
pid=$(cat "$work/pid")
kill -TERM "$pid"
code=0
# Not our child (started by start.sh): poll until it is gone, then read the log.
i=0
while kill -0 "$pid" 2>/dev/null && [ $i -lt 600 ]; do i=$((i + 1)); sleep 0.05; done
if ! grep -q "drivetrain serve: stopped" "$work/log.new"; then
  echo "blackbox.sh: the server did not stop cleanly on SIGTERM" >&2; code=1
fi
if [ $status = 0 ] && [ $code = 0 ]; then
  rm -rf "$work"
  if [ -n "$pgdb" ]; then
    psql "$DRIVETRAIN_TEST_PG" -qAt -c "DROP DATABASE IF EXISTS $pgdb WITH (FORCE)" \
      >/dev/null || true
  fi
else
  echo "blackbox.sh: FAILED; logs in $work" >&2; exit 1
fi
