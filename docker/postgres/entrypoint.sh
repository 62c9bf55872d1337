#!/bin/sh
# The PostgreSQL container's start (docker/postgres/Dockerfile), as the postgres user.
#
# First start (no cluster in $PGDATA, the volume): initdb (UTF8, C collation; local
# connections by peer, every TCP one by scram-sha-256 password), then, on a server that
# listens on its socket only, the service's role and database (POSTGRES_USER, POSTGRES_DB,
# the password read from POSTGRES_PASSWORD_FILE, a compose secret); the cluster is marked
# complete last. Every start then exec's postgres in the foreground (PID 1 under tini: it
# gets the stop signal itself), listening on every address of the container; arguments go
# to postgres (e.g. -c max_connections=200); a first argument that is not an option is run
# instead of the server (docker run IMAGE psql -h postgres ...), nothing initialised.
#   PGDATA                  the cluster (default /var/lib/postgresql/data, the volume)
#   PGPORT                  5432
#   POSTGRES_USER           the service's role (drivetrain)
#   POSTGRES_DB             its database (drivetrain)
#   POSTGRES_PASSWORD_FILE  its password, first line of the file (needed on first start)
# A first start that was interrupted leaves a cluster without the mark: it is refused, with
# what to do, rather than guessed at.
set -eu
case ${1:-} in ""|-*) ;; *) exec "$@" ;; esac
: "${PGDATA:=/var/lib/postgresql/data}" "${PGPORT:=5432}"
: "${POSTGRES_USER:=drivetrain}" "${POSTGRES_DB:=drivetrain}"
export PGDATA PGPORT
mark="$PGDATA/drivetrain-initialized"
say() { echo "postgres-entrypoint: $*" >&2; }

if [ "$(id -u)" = 0 ]; then
  say "runs as root; PostgreSQL refuses that: run the image as its user postgres"; exit 1
fi
if [ ! -s "$PGDATA/PG_VERSION" ]; then
  pwfile=${POSTGRES_PASSWORD_FILE:-}
  [ -n "$pwfile" ] || { say "first start: POSTGRES_PASSWORD_FILE is not set (the password of role $POSTGRES_USER)"; exit 1; }
  [ -r "$pwfile" ] || { say "first start: cannot read POSTGRES_PASSWORD_FILE $pwfile"; exit 1; }
  pw=$(head -n 1 "$pwfile")
  [ -n "$pw" ] || { say "first start: POSTGRES_PASSWORD_FILE $pwfile is empty"; exit 1; }
  if [ -n "$(ls -A "$PGDATA" 2>/dev/null)" ]; then
    say "$PGDATA is not empty but holds no cluster (no PG_VERSION): refusing to initdb over it"; exit 1
  fi
  say "first start: initdb in $PGDATA"
  initdb -D "$PGDATA" -U postgres -E UTF8 --locale=C --auth-local=peer \
    --auth-host=scram-sha-256 --no-instructions >/dev/null
  # The nodes connect from other containers.
  printf '%s\n' "host all all 0.0.0.0/0 scram-sha-256" "host all all ::/0 scram-sha-256" \
    >>"$PGDATA/pg_hba.conf"
  pg_ctl -D "$PGDATA" -w -s -o "-c listen_addresses= -k /var/run/postgresql" start >/dev/null
  psql -X -q -v ON_ERROR_STOP=1 -h /var/run/postgresql -U postgres -d postgres \
       -v user="$POSTGRES_USER" -v db="$POSTGRES_DB" -v pw="$pw" <<'EOS'
CREATE ROLE :"user" LOGIN PASSWORD :'pw';
CREATE DATABASE :"db" OWNER :"user";
EOS
  pg_ctl -D "$PGDATA" -w -s -m fast stop
  date -u +%Y-%m-%dT%H:%M:%SZ >"$mark"
  say "first start: role $POSTGRES_USER, database $POSTGRES_DB"
elif [ ! -f "$mark" ]; then
  say "$PGDATA holds a cluster whose first start did not finish (no $mark): remove the volume and start again"
  exit 1
fi
exec postgres -D "$PGDATA" -c listen_addresses='*' "$@"
