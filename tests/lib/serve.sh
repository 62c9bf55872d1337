# Sourced by the shell tests and bench/ (POSIX sh): starts `drivetrain serve` and waits for
# its start contract, the --port-file (server/serve.c: one line "PORT\n", written by a
# rename once the daemon listens, removed at a clean stop), then for /healthz to answer 200.
# Nobody parses the "listening on" log line. tests/server/harness.c is the C twin.
#   serve_spawn LOG PORTFILE CMD [ARGS...]
#     runs CMD (a `drivetrain serve ...`, or `env VAR=... /bin/sh docker/entrypoint.sh`; it
#     must exec the daemon) in the background, DRIVETRAIN_PORT_FILE=PORTFILE, stdout to
#     /dev/null, stderr appended to LOG; sets serve_pid, serve_port and serve_url. Returns 0
#     once /healthz is 200; the daemon's exit status (1 if 0) when it stopped first; 124 when
#     it did not come up within SERVE_TRIES x 0.05 s (default 1200; it is then left running).
#     SERVE_HEALTHZ=no: the port file alone (a test that starts a daemon whose /healthz may
#     say 503, a full disk).
#   serve_wait PID PORTFILE: the waiting half, for a daemon started otherwise; an exit is
#     the status `wait` gives (127 for a process not the shell's child). Sets serve_port and
#     serve_url.
serve_spawn() {
  _ss_log=$1 _ss_file=$2; shift 2
  rm -f "$_ss_file"
  DRIVETRAIN_PORT_FILE=$_ss_file "$@" >/dev/null 2>>"$_ss_log" &
  serve_pid=$!
  serve_wait "$serve_pid" "$_ss_file"
}

serve_wait() {
  _sw_pid=$1 _sw_file=$2 _sw_i=0
  serve_port="" serve_url=""
  while :; do
    if _sw_p=$(cat "$_sw_file" 2>/dev/null) && [ -n "$_sw_p" ] &&
       { [ "${SERVE_HEALTHZ:-yes}" = no ] ||
         curl -fs -o /dev/null "http://127.0.0.1:$_sw_p/healthz"; }; then
      serve_port=$_sw_p serve_url="http://127.0.0.1:$_sw_p"
      return 0
    fi
    if ! kill -0 "$_sw_pid" 2>/dev/null; then
      _sw_c=0; wait "$_sw_pid" 2>/dev/null || _sw_c=$?
      return $((_sw_c ? _sw_c : 1))
    fi
    _sw_i=$((_sw_i + 1))
    [ "$_sw_i" -le "${SERVE_TRIES:-1200}" ] || return 124
    sleep 0.05
  done
}
