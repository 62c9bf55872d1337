#!/bin/sh
# The one way `drivetrain serve` is started in the container, and by the API tests natively
# (tests/server/test_server.c in self mode runs this script with DRIVETRAIN_BIN set), so both
# paths stay one.
#
# Configuration is the server's own: flags and the DRIVETRAIN_* variables of
# `drivetrain serve --help` (LISTEN, DB, WORKERS, TOKEN_FILE, GRACE, ...). This script only
# fills in the container's defaults for what is unset, then exec's the binary, so that it
# becomes PID 1 (or the test's child) and receives SIGTERM/SIGINT itself: no shell stays in
# between to swallow them. (The store creates the database's folder; the server checks the
# token file.)
#   DRIVETRAIN_BIN     the binary (default /usr/local/bin/drivetrain, where the image has it)
#   DRIVETRAIN_LISTEN  default 0.0.0.0:8080: inside the container only; compose publishes the
#                      port on the host's loopback. The native tests pass 127.0.0.1:0.
#   DRIVETRAIN_DB      default /var/lib/drivetrain/drivetrain.db (the image's volume); or a
#                      postgresql:// URL (docker/compose.cluster.yml)
#   DRIVETRAIN_DB_PASSWORD_FILE  a file whose first line is the PostgreSQL password: given
#                      to libpq as PGPASSWORD (in the server's environment only), so the
#                      URL carries none (a compose secret, not a variable docker inspect shows)
# Arguments are passed to `drivetrain serve` (flags win over the variables).
set -eu
: "${DRIVETRAIN_BIN:=/usr/local/bin/drivetrain}"
: "${DRIVETRAIN_LISTEN:=0.0.0.0:8080}"
: "${DRIVETRAIN_DB:=/var/lib/drivetrain/drivetrain.db}"
export DRIVETRAIN_LISTEN DRIVETRAIN_DB
if [ -n "${DRIVETRAIN_DB_PASSWORD_FILE:-}" ]; then
  PGPASSWORD=$(head -n 1 "$DRIVETRAIN_DB_PASSWORD_FILE") ||
    { echo "drivetrain: cannot read DRIVETRAIN_DB_PASSWORD_FILE $DRIVETRAIN_DB_PASSWORD_FILE" >&2; exit 1; }
  export PGPASSWORD
  unset DRIVETRAIN_DB_PASSWORD_FILE
fi
exec "$DRIVETRAIN_BIN" serve "$@"
