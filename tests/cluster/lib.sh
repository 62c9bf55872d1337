# Sourced by the cluster tests (tests/cluster/*.sh, ctest label "cluster"): several native
# `drivetrain serve` processes on one throwaway PostgreSQL 15 (scripts/pg-cluster.sh, as it
# documents: Debian's postgresql-15 as the postgres user, unix socket only). No Docker.
#   . tests/cluster/lib.sh DRIVETRAIN_BINARY
# Sets $work (a fresh folder, removed at the end unless a check failed) and the EXIT trap:
# every node this test started is killed (by its pid) and the cluster stopped, whatever
# happens. Truth comes from the store (psql on the jobs table) and from the API; JSON is read
# by PostgreSQL itself (json_* functions through psql), so nothing but sh, curl and psql.
#   pg_up                      starts the cluster; sets $PGURL (the role drivetrain's URL)
#   node_start NAME [FLAGS]    a node on 127.0.0.1:0, --db $PGURL --node-id NAME (flags
#                              after: --lease, --workers, ...); sets NAME's port and url
#   node_try NAME [FLAGS]      the same, but 0 when it serves, else its exit status (its
#                              log in $work/NAME.log)
#   node_url NAME, node_pid NAME, node_kill9 NAME, node_stop NAME (SIGTERM, waits)
#   q SQL                      one psql query on the database drivetrain, unaligned output
#   jq_ JSON EXPR              EXPR (SQL over the json value j) evaluated by PostgreSQL
#   same_json A B PATH         two JSON texts equal at PATH, but for solver.wall_seconds
#   http METHOD URL [BODY] [HEADER...]   sets $code, $body, $headers (curl)
#   wait_for SECONDS WHAT CMD...         until CMD succeeds; fails the test naming WHAT
#   state_is URL ID STATE, running_on ID (sets $r, the node)   conditions for wait_for
#   job_running URL BODY       POST, then running: sets $id, $r (its node), $other
#   check COND-STATUS MESSAGE / fail MESSAGE   count a failure (the test goes on)
#   finish                     exit status and the summary line
# The helpers' own variables start with _ (sh has no locals: a caller's $n or $u stays its).
# Bound: the waits' limits are generous hang guards on a loaded 2-core machine, never the
# property checked; what a test measures (seconds to failover, to cancel) it prints.
set -eu
BIN=$1
top=$(cd "$(dirname "$0")/../.." && pwd)
PGSH="$top/scripts/pg-cluster.sh"
. "$top/tests/lib/serve.sh"
NAME=$(basename "$0" .sh)
work=$(mktemp -d "/tmp/dt-$NAME-XXXXXX")
chmod 755 "$work"
failures=0
nodes=""
say() { echo "== $NAME: $*"; }
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
skip() { echo "$NAME: skipped: $*"; rm -rf "$work"; trap - EXIT; exit 77; }
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.2f", b - a }'; }

cleanup() {
  rc=$?
  trap - EXIT INT TERM
  for _n in $nodes; do
    _p=$(cat "$work/$_n.pid" 2>/dev/null) || continue
    kill -9 "$_p" 2>/dev/null || true
  done
  [ ! -d "$work/pg" ] || sh "$PGSH" stop "$work/pg" >/dev/null 2>&1 || true
  if [ "$rc" = 0 ] && [ "$failures" = 0 ] && [ -z "${KEEP_TMP:-}" ]; then rm -rf "$work"
  elif [ "$rc" != 77 ]; then echo "$NAME: logs in $work"; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# ---- PostgreSQL ----------------------------------------------------------------------------
[ -x /usr/lib/postgresql/15/bin/initdb ] || skip "no PostgreSQL 15 (/usr/lib/postgresql/15/bin/initdb)"
command -v psql >/dev/null 2>&1 || skip "no psql"
pg_up() {
  PGURL=$(sh "$PGSH" start "$work/pg") || { echo "FAIL: scripts/pg-cluster.sh start"; exit 1; }
  # The cluster's own folder (pg-cluster.sh keeps it in DIR/cluster): its data and socket.
  PGRUN=$(cat "$work/pg/cluster")
}
# The server process of the cluster, as its owner (root: the postgres user).
pg_ctl_() {
  if [ "$(id -u)" = 0 ]; then runuser -u postgres -- /usr/lib/postgresql/15/bin/pg_ctl "$@"
  else /usr/lib/postgresql/15/bin/pg_ctl "$@"; fi
}
q() { psql "$PGURL" -X -q -At -v ON_ERROR_STOP=1 -c "$1"; }
# jq_ JSON EXPR: EXPR is SQL over j (the JSON value), e.g. "j->>'state'".
# (psql interpolates :'j' in what it reads, not in -c.)
jq_() { echo "SELECT $2 FROM (SELECT :'j'::json AS j) x;" | psql "$PGURL" -X -q -At -v ON_ERROR_STOP=1 -v j="$1"; }
# same_json A B PATH: the two JSON texts' values at PATH (a jsonb path, e.g. {summary}) are
# equal, with the solver's wall seconds left out (the one figure a rerun changes).
same_json() {
  echo "SELECT ((:'a'::jsonb #> :'p') #- '{solver,wall_seconds}') = ((:'b'::jsonb #> :'p') #- '{solver,wall_seconds}');" |
    psql "$PGURL" -X -q -At -v ON_ERROR_STOP=1 -v a="$1" -v b="$2" -v p="$3" | grep -qx t
}

# ---- nodes ---------------------------------------------------------------------------------
node_try() {   # NAME [serve flags...]: 0 serving, else the status it exited with (log kept)
  _n=$1; shift
  : >"$work/$_n.log"
  case " $nodes " in *" $_n "*) ;; *) nodes="$nodes $_n" ;; esac
  _c=0
  SERVE_TRIES=600 serve_spawn "$work/$_n.log" "$work/$_n.port-file" \
    "$BIN" serve --listen 127.0.0.1:0 --db "$PGURL" --node-id "$_n" "$@" || _c=$?
  echo "$serve_pid" >"$work/$_n.pid"
  [ $_c = 0 ] || return $_c
  echo "$serve_port" >"$work/$_n.port"
}
node_start() {   # NAME [serve flags...]
  node_try "$@" || { tail -n 20 "$work/$1.log"; echo "FAIL: node $1 did not start"; exit 1; }
}
node_url() { echo "http://127.0.0.1:$(cat "$work/$1.port")"; }
node_pid() { cat "$work/$1.pid"; }
node_kill9() {
  _p=$(node_pid "$1")
  kill -9 "$_p"
  wait "$_p" 2>/dev/null || true
}
node_stop() {
  _p=$(node_pid "$1")
  kill -TERM "$_p" 2>/dev/null || return 0
  _c=0
  wait "$_p" || _c=$?
  [ "$_c" = 0 ] || fail "node $1 exited $_c on SIGTERM"
}

# ---- HTTP ----------------------------------------------------------------------------------
http() {   # METHOD URL [BODY] [HEADER...]
  _m=$1 _u=$2; shift 2
  _b=""
  if [ $# -gt 0 ]; then _b=$1; shift; fi
  set -- -s -S -X "$_m" -D "$work/.h" -o "$work/.b" -w '%{http_code}' "$@"
  if [ -n "$_b" ]; then set -- "$@" -H 'Content-Type: application/json' --data-binary "$_b"; fi
  code=$(curl "$@" "$_u") || code=000
  body=$(cat "$work/.b" 2>/dev/null || true)
  headers=$(tr -d '\r' <"$work/.h" 2>/dev/null || true)
  rm -f "$work/.b" "$work/.h"
}
header() { echo "$headers" | sed -n "s/^$1: *//Ip" | tail -n 1; }

wait_for() {   # SECONDS WHAT CMD...: 0 when CMD succeeded in time, else 1 (and a failure)
  _lim=$1 _what=$2; shift 2
  _t0w=$(now)
  while ! "$@"; do
    if [ "$(awk -v a="$_t0w" -v b="$(now)" -v l="$_lim" 'BEGIN { print (b - a > l) }')" = 1 ]; then
      fail "$_what: not within ${_lim} s"; return 1
    fi
    sleep 0.05
  done
}

# state_is URL ID STATE: the job's state, asked of URL, is STATE (for wait_for)
state_is() { http GET "$1/v1/jobs/$2"; [ "$code" = 200 ] && [ "$(jq_ "$body" "j->>'state'")" = "$3" ]; }
# running_on ID: the job runs, on node $r (the store's jobs.node)
running_on() { r=$(q "SELECT node FROM jobs WHERE id = '$1' AND state = 'running'"); [ -n "$r" ]; }
# job_running URL BODY: POSTs the job (sets $id) and waits until it runs (sets $r, its node,
# and $other, the other of nodes a and b); 1 (a failure counted) when either does not happen
job_running() {
  http POST "$1/v1/jobs" "$2"
  [ "$code" = 202 ] || { fail "POST: $code $body"; return 1; }
  id=$(jq_ "$body" "j->>'id'")
  wait_for 120 "job $id running" running_on "$id" || return 1
  case $r in a) other=b ;; *) other=a ;; esac
}

finish() {
  if [ "$failures" = 0 ]; then echo "$NAME: passed"; exit 0; fi
  echo "$NAME: $failures failure(s)"; exit 1
}

# The binary must speak PostgreSQL (a build without libpq refuses the URL at once).
if "$BIN" serve --help 2>&1 | grep -q 'postgresql'; then :; else
  skip "this drivetrain serve takes no postgresql:// --db (its --help names none)"
fi
