# Sourced by the server benchmarks: a fresh folder $work, removed on exit with the server
# stopped (SIGTERM); serve_start BIN DB LOG [serve flags] starts `BIN serve` on a free loopback
# port with the database DB (its log into LOG) and sets $pid, $port and $base, through
# tests/lib/serve.sh (the daemon's --port-file, then /healthz; a BIN built before --port-file,
# the "before" of a comparison, is waited for by its "listening on" line); serve_stop,
# submit and wait_done below.
. "$(dirname "$0")/../tests/lib/serve.sh"
work=$(mktemp -d)
pid=""
trap 'if [ -n "$pid" ]; then kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; fi; rm -rf "$work"' EXIT
serve_start() {
  _bin=$1 _db=$2 _log=$3
  shift 3
  : >"$_log"
  _rc=0
  if "$_bin" serve --help | grep -q -- --port-file; then
    SERVE_TRIES=200 serve_spawn "$_log" "$_log.port" \
      "$_bin" serve --listen 127.0.0.1:0 --db "$_db" "$@" || _rc=$?
  else
    "$_bin" serve --listen 127.0.0.1:0 --db "$_db" "$@" 2>"$_log" &
    serve_pid=$! serve_port=""
    for _ in $(seq 1 200); do
      serve_port=$(sed -n 's/^listening on 127\.0\.0\.1:\([0-9]*\)$/\1/p' "$_log" | head -n 1)
      [ -n "$serve_port" ] && break
      sleep 0.05
    done
    [ -n "$serve_port" ] || _rc=1
    serve_url="http://127.0.0.1:$serve_port"
  fi
  pid=$serve_pid
  [ $_rc = 0 ] || { echo "server did not start"; cat "$_log"; exit 1; }
  port=$serve_port
  base=$serve_url
}
# serve_stop: stops the server started last. submit SCENARIO: a new job of that scenario, its
# id printed. wait_done ID: waits until the job has succeeded (at most a minute).
serve_stop() {
  kill "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  pid=""
}
submit() {
  curl -sf -X POST -H 'Content-Type: application/json' -d "{\"scenario\":\"$1\"}" \
    "$base/v1/jobs" | sed -n 's/.*"id":"\([0-9a-f]*\)".*/\1/p'
}
wait_done() {
  for _ in $(seq 1 600); do
    curl -sf "$base/v1/jobs/$1" | grep -q '"state":"succeeded"' && return 0
    sleep 0.1
  done
  echo "job $1 did not finish"; exit 1
}
