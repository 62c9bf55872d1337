#!/bin/sh
# What crosses nodes (issue 14), two nodes on one PostgreSQL, one worker each:
#  - /v1/nodes on either node lists both, alive, with their workers, host, started_at and
#    heartbeat_at; a node running a job shows busy 1 (its heartbeat, every 0.5 s), 0 after;
#  - cancel across nodes: a long job running on one node, cancelled through the other,
#    ends cancelled (API.md: a running job within a fraction of a second; here the
#    runner hears of it through its heartbeat) and is not run again; printed: the seconds
#    from the cancel's 202 to the state cancelled;
#  - idempotency across nodes: the same Idempotency-Key and body on A then B gives the same
#    job (202, then 200); with another body 409; two at once, one to each node, give one job;
#  - jobs_done of each node in /v1/nodes is the number of jobs the store says it finished;
#  - result reuse across nodes: a job with the physics of one run on node a, submitted with
#    only node b up, succeeds on b sharing a's results (reused_from, the same summary).
#   across_nodes.sh DRIVETRAIN_BINARY
. "$(dirname "$0")/lib.sh"
pg_up
node_start a --workers 1 --lease 5
node_start b --workers 1 --lease 5
A=$(node_url a) B=$(node_url b)
url_of() { case $1 in a) echo "$A" ;; *) echo "$B" ;; esac; }

say "/v1/nodes"
node_field() {   # URL NODE FIELD
  http GET "$1/v1/nodes"
  [ "$code" = 200 ] || { echo "?"; return; }
  jq_ "$body" "(SELECT e->>'$3' FROM json_array_elements(j->'nodes') e WHERE e->>'id' = '$2')"
}
for u in "$A" "$B"; do
  for n in a b; do
    [ "$(node_field "$u" $n alive)" = true ] || fail "$u/v1/nodes: node $n not alive"
    [ "$(node_field "$u" $n workers)" = 1 ] || fail "$u/v1/nodes: node $n workers $(node_field "$u" $n workers)"
    [ -n "$(node_field "$u" $n host)" ] && [ -n "$(node_field "$u" $n started_at)" ] &&
      [ -n "$(node_field "$u" $n heartbeat_at)" ] || fail "$u/v1/nodes: node $n lacks host/started_at/heartbeat_at"
  done
done
http GET "$A/v1/nodes"
echo "   $(jq_ "$body" "(SELECT string_agg(e->>'id' || ' alive=' || (e->>'alive') || ' busy=' || (e->>'busy') || ' done=' || (e->>'jobs_done'), '; ') FROM json_array_elements(j->'nodes') e)")"

say "cancel across nodes"
LONG='{"scenario":"local","output":{"duration":30,"discard":29.9},"label":"cancel-across"}'
http POST "$A/v1/jobs" "$LONG"
[ "$code" = 202 ] || { echo "FAIL: POST: $code $body"; exit 1; }
id=$(jq_ "$body" "j->>'id'")
wait_for 120 "job $id running" running_on "$id" || exit 1
runner=$r
case $runner in a) via=b ;; *) via=a ;; esac
busy_is() { [ "$(node_field "$1" "$2" busy)" = "$3" ]; }
wait_for 10 "node $runner busy 1 in /v1/nodes of node $via" busy_is "$(url_of $via)" "$runner" 1 || true
sleep 0.5                              # well into the run
http POST "$(url_of $via)/v1/jobs/$id/cancel"
tc=$(now)
[ "$code" = 202 ] || fail "cancel through node $via: $code $body"
wait_for 20 "job $id cancelled (running on $runner, cancelled through $via)" state_is "$(url_of $via)" "$id" cancelled &&
  echo "   running on node $runner, cancelled through node $via: cancelled $(since "$tc") s after the 202"
grep -q "job $id running -> cancelled" "$work/$runner.log" || fail "node $runner's log does not say it cancelled $id"
sleep 1.5                              # a lease's worth of heartbeats: it must stay cancelled
[ "$(q "SELECT state || ' ' || attempts FROM jobs WHERE id = '$id'")" = "cancelled 1" ] ||
  fail "job $id after the cancel: $(q "SELECT state || ' ' || attempts FROM jobs WHERE id = '$id'")"
wait_for 10 "node $runner busy 0 again" busy_is "$A" "$runner" 0 || true

say "idempotency across nodes"
K1="across-$$-1"
J='{"output":{"duration":0.05,"discard":0},"label":"idem-across"}'
http POST "$A/v1/jobs" "$J" -H "Idempotency-Key: $K1"
c1=$code id1=$(jq_ "$body" "j->>'id'")
http POST "$B/v1/jobs" "$J" -H "Idempotency-Key: $K1"
c2=$code id2=$(jq_ "$body" "j->>'id'")
echo "   key on A: $c1 $id1; the same on B: $c2 $id2"
[ "$c1" = 202 ] && [ "$c2" = 200 ] && [ "$id1" = "$id2" ] || fail "same key on A then B: $c1 $id1, then $c2 $id2"
http POST "$B/v1/jobs" '{"output":{"duration":0.06,"discard":0},"label":"idem-across"}' -H "Idempotency-Key: $K1"
[ "$code" = 409 ] || fail "same key, another body, on B: $code, not 409"
# Both at once, one to each node: one job, the same id in both answers.
for r in 1 2 3 4 5; do
  K="across-$$-race-$r"
  Jr="{\"output\":{\"duration\":0.05,\"discard\":0,\"noise\":{\"snr_db\":20,\"seed\":$r}},\"label\":\"idem-race\"}"
  cpids=""
  for n in a b; do
    curl -s -o "$work/race.$n" -w '%{http_code}' -H 'Content-Type: application/json' \
      -H "Idempotency-Key: $K" --data-binary "$Jr" "$(url_of $n)/v1/jobs" >"$work/race.$n.code" &
    cpids="$cpids $!"
  done
  for p in $cpids; do wait "$p" || true; done   # the curls (a bare wait would wait for the nodes)
  ia=$(jq_ "$(cat "$work/race.a")" "j->>'id'") ib=$(jq_ "$(cat "$work/race.b")" "j->>'id'")
  codes="$(cat "$work/race.a.code") $(cat "$work/race.b.code")"
  case $codes in "202 200"|"200 202") ;; *) fail "key $K sent to both at once: $codes" ;; esac
  [ "$ia" = "$ib" ] && [ -n "$ia" ] || fail "key $K sent to both at once: ids $ia and $ib"
  [ "$(q "SELECT count(*) FROM jobs WHERE idem_key = '$K'")" = 1 ] || fail "key $K: $(q "SELECT count(*) FROM jobs WHERE idem_key = '$K'") jobs"
done

say "jobs_done per node against the store"
none_left() { [ "$(q "SELECT count(*) FROM jobs WHERE state IN ('queued', 'running')")" = 0 ]; }
wait_for 60 "no job left" none_left || true
sleep 1                                # one more heartbeat of each
for n in a b; do
  fin=$(q "SELECT count(*) FROM jobs WHERE node = '$n' AND state IN ('succeeded', 'failed', 'cancelled')")
  d=$(node_field "$A" $n jobs_done)
  echo "   node $n: jobs_done $d, finished by it in the store $fin"
  [ "$d" = "$fin" ] || fail "node $n: jobs_done $d, the store has $fin jobs finished by it"
done
say "result reuse across nodes"
# The first run on node a alone, the same physics (another label) then on node b alone:
# b must share a's results instead of running.
node_stop b
R='{"scenario":"profile","output":{"duration":1,"discard":0.5},"label":"reuse-1"}'
http POST "$A/v1/jobs" "$R"
r1=$(jq_ "$body" "j->>'id'")
wait_for 120 "job $r1 succeeded" state_is "$A" "$r1" succeeded || true
node_start b --workers 1 --lease 5
node_stop a
B=$(node_url b)
http POST "$B/v1/jobs" '{"scenario":"profile","output":{"duration":1,"discard":0.5},"label":"reuse-2"}'
r2=$(jq_ "$body" "j->>'id'")
wait_for 120 "job $r2 succeeded" state_is "$B" "$r2" succeeded || true
[ "$(q "SELECT node FROM jobs WHERE id = '$r1'") $(q "SELECT node FROM jobs WHERE id = '$r2'")" = "a b" ] ||
  fail "jobs $r1 and $r2 ran on nodes $(q "SELECT node FROM jobs WHERE id IN ('$r1', '$r2') ORDER BY seq" | tr '\n' ' '), not a then b"
[ "$(q "SELECT reused_from FROM jobs WHERE id = '$r2'")" = "$(q "SELECT seq FROM jobs WHERE id = '$r1'")" ] ||
  fail "job $r2 (node b) did not reuse job $r1's results (node a): reused_from '$(q "SELECT reused_from FROM jobs WHERE id = '$r2'")'"
grep -q "job $r2 running -> succeeded.*reused" "$work/b.log" || fail "node b's log does not say job $r2 reused results"
http GET "$B/v1/jobs/$r1"; s1=$body
http GET "$B/v1/jobs/$r2"; s2=$body
same_json "$s1" "$s2" '{summary}' || fail "the reused job's summary differs from its source's"
echo "   job $r2 on node b reused job $r1's results (node a)"
node_stop b
finish
