#!/bin/sh
# A throwaway PostgreSQL 15 cluster for the tests (Debian's postgresql-15).
#   pg-cluster.sh start DIR         starts one (or finds the one already running), prints its URL
#   pg-cluster.sh url DIR           prints the URL of the running cluster (status 1 if none)
#   pg-cluster.sh exec DIR CMD...   runs CMD with DRIVETRAIN_TEST_PG set to that URL
#   pg-cluster.sh psql DIR ARGS...  psql as the superuser (postgres) on the cluster
#   pg-cluster.sh stop DIR          stops it and removes DIR (nothing running: nothing to do)
# PostgreSQL refuses to run as root, so as root the server runs as the `postgres` user
# (runuser), otherwise as the caller. Its data and its unix socket live in a fresh folder
# under /tmp that this user owns (a socket path has ~100 bytes at most, and the postgres user
# may not be allowed into DIR's parents); DIR, the handle, keeps its path, the URL and the log.
# No TCP: listen_addresses is empty, the port only names the socket file. fsync off (tests).
# The URL names the role `drivetrain` (password `drivetrain`, scram-sha-256, owner of the
# database `drivetrain`, CREATEDB); the superuser connects by peer authentication only.
# Environment: PG_BIN (default /usr/lib/postgresql/15/bin), PG_PORT (5432),
# PG_TMP (/tmp, where the cluster's folder goes), PG_EXTRA_CONF (lines for postgresql.conf),
# PG_LISTEN (a loopback address such as 127.0.0.1: TCP there too, on PG_PORT, which the
# caller picks free; the URL then names host:port, and the socket stays).
set -eu
PG_BIN=${PG_BIN:-/usr/lib/postgresql/15/bin}
PG_PORT=${PG_PORT:-5432}
usage() { echo "usage: pg-cluster.sh start|stop|url|exec|psql DIR [CMD...]" >&2; exit 2; }
[ $# -ge 2 ] || usage
cmd=$1 dir=$2
shift 2
die() { echo "pg-cluster.sh: $*" >&2; exit 1; }

if [ "$(id -u)" = 0 ]; then
  pguser=postgres
  id "$pguser" >/dev/null 2>&1 ||
    die "running as root needs a 'postgres' user (apt-get install postgresql-15)"
  as_pg() { runuser -u "$pguser" -- "$@"; }
else
  pguser=$(id -un)
  as_pg() { "$@"; }
fi

# The running cluster of DIR, or nothing: sets run (its folder) and returns 0 when it answers.
running() {
  [ -f "$dir/cluster" ] || return 1
  run=$(cat "$dir/cluster")
  [ -d "$run/data" ] || return 1
  PG_PORT=$(cat "$dir/port" 2>/dev/null || echo "$PG_PORT")
  # pg_isready rather than pg_ctl status: a killed postmaster left unreaped (a zombie)
  # still passes kill -0.
  "$PG_BIN/pg_isready" -q -h "$run" -p "$PG_PORT" >/dev/null 2>&1
}
url_of() {
  listen=$(cat "$dir/listen" 2>/dev/null || true)
  if [ -n "$listen" ]; then
    echo "postgresql://drivetrain:drivetrain@$listen/drivetrain"
  else
    echo "postgresql://drivetrain:drivetrain@/drivetrain?host=$1&port=$PG_PORT"
  fi
}
stop_cluster() {
  if [ -f "$dir/cluster" ]; then
    run=$(cat "$dir/cluster")
    case $run in /*/dt-pg-*) ;; *) die "$dir/cluster does not name a cluster folder: $run" ;; esac
    if [ -d "$run/data" ]; then
      as_pg "$PG_BIN/pg_ctl" -D "$run/data" -m immediate -w -t 30 stop >/dev/null 2>&1 || true
      # A postmaster that would not stop (pg_ctl gave up): kill it by its own pid file.
      if [ -f "$run/data/postmaster.pid" ]; then
        pid=$(head -1 "$run/data/postmaster.pid")
        [ -n "$pid" ] && kill -9 "$pid" 2>/dev/null || true
      fi
    fi
    rm -rf "$run"
  fi
}

case $cmd in
start)
  if running; then url_of "$run"; exit 0; fi
  [ -x "$PG_BIN/initdb" ] || die "no $PG_BIN/initdb (apt-get install postgresql-15)"
  stop_cluster # a stale one (killed, rebooted): start afresh
  mkdir -p "$dir"
  dir=$(cd "$dir" && pwd)
  run=$(mktemp -d "${PG_TMP:-/tmp}/dt-pg-XXXXXX")
  echo "$run" >"$dir/cluster"
  echo "$PG_PORT" >"$dir/port"
  rm -f "$dir/listen"
  case ${PG_LISTEN:-} in
    '') ;;
    127.*|::1|localhost) echo "${PG_LISTEN}:$PG_PORT" >"$dir/listen" ;;
    *) die "PG_LISTEN=$PG_LISTEN: only a loopback address" ;;
  esac
  chown "$pguser" "$run"
  chmod 700 "$run"
  cd "$run" # the postgres user may not enter the caller's folder
  echo drivetrain >"$run/pw"
  chown "$pguser" "$run/pw"
  if ! as_pg "$PG_BIN/initdb" -D "$run/data" -U postgres --auth-local=peer --auth-host=reject \
        --pwfile="$run/pw" -E UTF8 --locale=C.UTF-8 --no-sync >"$dir/initdb.log" 2>&1; then
    cat "$dir/initdb.log" >&2; die "initdb failed"
  fi
  rm -f "$run/pw"
  # The superuser by peer (the postgres OS user only); everyone else by password.
  cat >"$run/data/pg_hba.conf" <<EOF
local all postgres peer
local all all scram-sha-256
host all drivetrain 127.0.0.1/32 scram-sha-256
host all drivetrain ::1/128 scram-sha-256
EOF
  cat >>"$run/data/postgresql.conf" <<EOF
listen_addresses = '${PG_LISTEN:-}'
unix_socket_directories = '$run'
port = $PG_PORT
fsync = off
synchronous_commit = off
full_page_writes = off
max_connections = 200
shared_buffers = 64MB
logging_collector = off
log_min_messages = warning
${PG_EXTRA_CONF:-}
EOF
  if ! as_pg "$PG_BIN/pg_ctl" -D "$run/data" -l "$run/log" -w -t 60 start >/dev/null 2>&1; then
    cat "$run/log" >&2 2>/dev/null || true; stop_cluster; die "the server did not start"
  fi
  ln -sf "$run/log" "$dir/server.log"
  as_pg "$PG_BIN/psql" -h "$run" -p "$PG_PORT" -U postgres -d postgres -qAt -v ON_ERROR_STOP=1 \
    -c "CREATE ROLE drivetrain LOGIN CREATEDB PASSWORD 'drivetrain'" \
    -c "CREATE DATABASE drivetrain OWNER drivetrain" >/dev/null ||
    { stop_cluster; die "could not create the role and the database"; }
  url_of "$run" | tee "$dir/url"
  ;;
url)
  running || die "no cluster running in $dir"
  url_of "$run"
  ;;
exec)
  [ $# -ge 1 ] || usage
  running || die "no cluster running in $dir (pg-cluster.sh start $dir)"
  DRIVETRAIN_TEST_PG=$(url_of "$run") PG_CLUSTER_DIR=$dir exec "$@"
  ;;
psql)
  running || die "no cluster running in $dir"
  cd "$run"
  as_pg "$PG_BIN/psql" -h "$run" -p "$PG_PORT" -U postgres "$@"
  ;;
stop)
  stop_cluster
  rm -rf "$dir"
  ;;
*) usage ;;
esac
