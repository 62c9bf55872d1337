#!/bin/sh
# The libraries drivetrain loads on first use (render/gl_lazy.c, core/lapacke_lazy.c,
# server/store/pq_lazy.c, server/http/mhd_lazy.c; README "start-up"):
#  - the binary does not link libpq, libmicrohttpd, LAPACKE or OSMesa (no DT_NEEDED entry),
#    and its modal analysis, which loads LAPACKE, works;
#  - drivetrain_nolibs, the same program whose four loaders name sonames that exist nowhere
#    (a test-only build, tests/server/CMakeLists.txt), runs a job (a run needs none of them),
#    and each command that needs one fails with exit 1 and a message naming the library and
#    giving dlerror()'s reason, never a crash: modal (LAPACKE), serve on a postgresql:// URL
#    (libpq), serve on SQLite (libmicrohttpd: the daemon cannot start), and an rk4 run without
#    solver.step (its step comes from the modes) fails saying to give solver.step.
#   test_lazy_libs.sh DRIVETRAIN NOLIBS
set -eu
bin=$1
nolibs=$2
work=$(mktemp -d /tmp/dt-lazylibs-XXXXXX)
trap 'rm -rf "$work"' EXIT
status=0
fail() { echo "FAIL: $*"; status=1; }
# expect_fail WHAT TEXT... -- CMD...: CMD exits 1 and its stderr holds every TEXT.
expect_fail() {
  what=$1; shift
  texts=""
  while [ "$1" != -- ]; do texts="$texts
$1"; shift; done
  shift
  rc=0
  "$@" >"$work/out" 2>"$work/err" </dev/null || rc=$?
  [ "$rc" = 1 ] || fail "$what: exit status $rc, not 1 ($(cat "$work/err"))"
  echo "$texts" | while IFS= read -r t; do
    [ -z "$t" ] || grep -qF -- "$t" "$work/err" ||
      { echo "FAIL: $what: stderr lacks \"$t\": $(cat "$work/err")"; echo x >>"$work/bad"; }
  done
  [ ! -f "$work/bad" ] || { status=1; rm -f "$work/bad"; }
  first=$(echo "$texts" | sed -n 2p)
  echo "ok: $what: $(grep -F -- "$first" "$work/err" | head -n 1)"
}

needed=$(objdump -p "$bin" | sed -n 's/^ *NEEDED *//p')
linked=0
for lib in libpq libmicrohttpd liblapacke libOSMesa; do
  if echo "$needed" | grep -q "^$lib\."; then fail "$bin links $lib"; linked=1; fi
done
[ $linked = 1 ] ||
  echo "ok: not linked: libpq libmicrohttpd liblapacke libOSMesa ($(echo "$needed" | wc -l) DT_NEEDED)"
"$bin" modal --scenario healthy >"$work/modes" 2>"$work/err" || fail "modal: $(cat "$work/err")"
[ "$(grep -c '^ *[0-9][0-9]* ' "$work/modes")" -gt 0 ] || fail "modal printed no mode"

# A short job, every file written, with none of the four libraries to be found.
echo '{"scenario":"healthy","output":{"duration":0.2,"discard":0.1}}' >"$work/job.json"
if "$nolibs" run "$work/job.json" --out "$work/run" --quiet 2>"$work/err"; then
  [ -f "$work/run/.drivetrain-run" ] && [ -f "$work/run/signals/dte.csv" ] &&
    [ -f "$work/run/spectra/dte.json" ] || fail "run without the libraries: files missing"
  echo "ok: run without the libraries"
else
  fail "run without the libraries: $(cat "$work/err")"
fi

expect_fail "modal without LAPACKE" "libdt-missing-lapacke.so.3" "cannot open shared object file" \
  -- "$nolibs" modal --scenario healthy
echo '{"scenario":"healthy","solver":{"method":"rk4"},"output":{"duration":0.01,"discard":0}}' \
  >"$work/rk4.json"
expect_fail "rk4 without LAPACKE" "modal analysis, which failed" "give solver.step" \
  -- "$nolibs" run "$work/rk4.json" --out "$work/rk4" --quiet
expect_fail "serve on PostgreSQL without libpq" "libdt-missing-pq.so.5" \
  "cannot open shared object file" "postgresql://127.0.0.1:1/nodb" \
  -- "$nolibs" serve --listen 127.0.0.1:0 --db postgresql://127.0.0.1:1/nodb
expect_fail "serve without libmicrohttpd" "libdt-missing-microhttpd.so.12" \
  "cannot open shared object file" \
  -- "$nolibs" serve --listen 127.0.0.1:0 --db "$work/nohttp.db" --workers 1 --grace 1
exit $status
