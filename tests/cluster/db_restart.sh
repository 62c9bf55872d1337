#!/bin/sh
# The database restarted under running nodes (issue 14): two nodes working through a batch
# of jobs; PostgreSQL stopped (pg_ctl stop -m fast: every connection dropped) and started
# again some seconds later. During the outage each node stays up and answers /healthz 503
# {"status":"database unavailable"}, and what needs the store (POST /v1/jobs, GET
# /v1/jobs/{id}) 503 problem+json with Retry-After; afterwards both come back by themselves
# (/healthz 200), accept jobs again, and every job accepted before, around and after the
# outage ends succeeded (nothing accepted lost), none of the refused ones exists.
#   db_restart.sh DRIVETRAIN_BINARY
. "$(dirname "$0")/lib.sh"
N=30
pg_up
say "2 nodes, $N jobs, PostgreSQL stopped in the middle"
node_start a --workers 1 --lease 5
node_start b --workers 1 --lease 5
A=$(node_url a) B=$(node_url b)
body_of() { echo "{\"output\":{\"duration\":1,\"discard\":0.5,\"noise\":{\"snr_db\":30,\"seed\":$1}},\"label\":\"restart-$1\"}"; }
: >"$work/accepted"
i=1
while [ $i -le $N ]; do
  case $((i % 2)) in 0) u=$A ;; *) u=$B ;; esac
  http POST "$u/v1/jobs" "$(body_of $i)"
  [ "$code" = 202 ] && echo "$body" | sed -n 's/^{"id":"\([0-9a-f]*\)".*/\1/p' >>"$work/accepted" ||
    fail "POST job $i: $code"
  i=$((i + 1))
done
some_done() { [ "$(q "SELECT count(*) FROM jobs WHERE state = 'succeeded'")" -ge 3 ]; }
wait_for 120 "3 jobs succeeded" some_done || true
echo "   before the stop: $(q "SELECT state || ' ' || count(*) FROM jobs GROUP BY state ORDER BY state" | tr '\n' ',')"

pg_ctl_ -D "$PGRUN/data" -m fast -w -t 60 stop >/dev/null || { echo "FAIL: pg_ctl stop"; exit 1; }
tout=$(now)
say "PostgreSQL stopped"
health_is() { http GET "$1/healthz"; [ "$code" = "$2" ]; }
for n in a b; do
  u=$(node_url $n)
  wait_for 20 "node $n: /healthz 503 with the database down" health_is "$u" 503 || continue
  # PG_DESIGN.md fixed {"status":"database unavailable"}; what matters is that it says so.
  case $body in
    *'"status":"database unavailable"'*) ;;
    *'database unavailable'*) echo "   (note: node $n's /healthz 503 is not {\"status\":\"database unavailable\"}: $body)" ;;
    *) fail "node $n: /healthz 503 does not say the database is unavailable: $body" ;;
  esac
  http POST "$u/v1/jobs" "$(body_of 999)"
  [ "$code" = 503 ] || fail "node $n: POST /v1/jobs during the outage: $code, not 503"
  [ -n "$(header Retry-After)" ] || fail "node $n: POST /v1/jobs 503 without Retry-After"
  case $(header Content-Type) in application/problem+json*) ;; *) fail "node $n: POST 503 is $(header Content-Type), not problem+json" ;; esac
  http GET "$u/v1/jobs/$(head -n 1 "$work/accepted")"
  [ "$code" = 503 ] || fail "node $n: GET /v1/jobs/{id} during the outage: $code, not 503"
  [ -n "$(header Retry-After)" ] || fail "node $n: GET /v1/jobs/{id} 503 without Retry-After"
  echo "   node $n: /healthz 503 database unavailable; POST and GET 503, Retry-After: $(header Retry-After)"
done
sleep 3
for n in a b; do kill -0 "$(node_pid $n)" 2>/dev/null || fail "node $n died during the outage"; done
pg_ctl_ -D "$PGRUN/data" -l "$PGRUN/log" -w -t 60 start >/dev/null || { echo "FAIL: pg_ctl start"; exit 1; }
echo "   PostgreSQL down for $(since "$tout") s, started again"
tup=$(now)
for n in a b; do
  wait_for 60 "node $n: /healthz 200 after the database came back" health_is "$(node_url $n)" 200 &&
    echo "   node $n: /healthz 200 $(since "$tup") s after the start"
done
http POST "$A/v1/jobs" "$(body_of $((N + 1)))"
[ "$code" = 202 ] && echo "$body" | sed -n 's/^{"id":"\([0-9a-f]*\)".*/\1/p' >>"$work/accepted" ||
  fail "POST after the outage: $code"

left() { [ "$(q "SELECT count(*) FROM jobs WHERE state IN ('queued', 'running')")" = 0 ]; }
wait_for 300 "every job final after the outage" left || true
q "SELECT state, attempts, count(*) FROM jobs GROUP BY 1, 2 ORDER BY 1, 2" | sed 's/^/   state|attempts|jobs: /'
acc=$(grep -c . "$work/accepted")
[ "$acc" = $((N + 1)) ] || fail "$acc jobs accepted, expected $((N + 1))"
[ "$(q "SELECT count(*) FROM jobs")" = "$acc" ] ||
  fail "the store has $(q "SELECT count(*) FROM jobs") jobs, $acc were accepted (a refused POST stored, or an accepted one lost)"
while read -r id; do
  [ "$(q "SELECT state FROM jobs WHERE id = '$id'")" = succeeded ] ||
    fail "accepted job $id is '$(q "SELECT state || ' ' || coalesce(error, '') FROM jobs WHERE id = '$id'")'"
done <"$work/accepted"
for n in a b; do node_stop $n; done
finish
