#!/bin/sh
# Failover (issue 14): a node killed with SIGKILL in the middle of a job loses nothing. Two
# nodes (one worker each, --lease 3) on one PostgreSQL; the job is seen running on one of
# them (the store's jobs.node), that node is killed -9; the job's lease lapses, the other
# node claims it again (attempts 2) and it succeeds; its results are those of a single-node
# run of the same body on SQLite (the reference: the same deterministic run through the
# other backend): every signal's samples byte for byte (CSV), the summary equal as JSON
# values but for the solver's wall seconds. Printed: the seconds from the kill to the
# success (the lease plus one run of the job).
# With same-id, the killed node is started again at once under the same --node-id (what a
# supervisor with fixed ids, such as compose with DRIVETRAIN_NODE_ID, does), and again until
# it is taken: refused (exit 1) while the dead node's heartbeat is within its lease, then
# taken; the job must not stay stuck on the id's earlier claim (the new process renewing a
# lease it does not run).
#   failover.sh DRIVETRAIN_BINARY [other|same-id]
. "$(dirname "$0")/lib.sh"
PHASE=${2:-other}
case $PHASE in other|same-id) ;; *) echo "failover.sh: other or same-id, not '$PHASE'"; exit 2 ;; esac
LEASE=3
BODY='{"scenario":"local","output":{"duration":6,"discard":5.5},"label":"failover"}'
pg_up                                  # (its psql reads the JSON, also the reference's)

say "reference: the job on a single node (SQLite)"
nodes="ref"
rc=0
SERVE_TRIES=600 serve_spawn "$work/ref.log" "$work/ref.port-file" \
  "$BIN" serve --listen 127.0.0.1:0 --db "$work/ref/ref.db" --workers 1 || rc=$?
echo "$serve_pid" >"$work/ref.pid"
[ $rc = 0 ] || { cat "$work/ref.log"; echo "FAIL: the reference server did not start"; exit 1; }
echo "$serve_port" >"$work/ref.port"
REF=$(node_url ref)
http POST "$REF/v1/jobs" "$BODY"
[ "$code" = 202 ] || { echo "FAIL: reference POST: $code $body"; exit 1; }
ref_id=$(jq_ "$body" "j->>'id'")
wait_for 300 "the reference job succeeded" state_is "$REF" "$ref_id" succeeded || exit 1
http GET "$REF/v1/jobs/$ref_id"
ref_job=$body
http GET "$REF/v1/jobs/$ref_id/signals"
signals=$(jq_ "$body" "(SELECT string_agg(s->>'name', ' ') FROM json_array_elements(j->'signals') s)")
for s in $signals; do
  curl -fsS "$REF/v1/jobs/$ref_id/signals/$s?format=csv" | sha256sum | cut -c1-64
done >"$work/ref.sums"
echo "   reference $ref_id: $(echo "$signals" | wc -w) signals"
node_stop ref
nodes=""

same_results() {   # URL ID: the job's results are the reference's
  ok=0
  http GET "$1/v1/jobs/$2"
  same_json "$ref_job" "$body" '{summary}' || { fail "job $2: summary differs from the single-node run's"; ok=1; }
  for s in $signals; do
    curl -fsS "$1/v1/jobs/$2/signals/$s?format=csv" | sha256sum | cut -c1-64
  done >"$work/got.sums"
  cmp -s "$work/ref.sums" "$work/got.sums" ||
    { fail "job $2: signal samples differ from the single-node run's ($(diff "$work/ref.sums" "$work/got.sums" | grep -c '^>') of $(echo "$signals" | wc -w))"; ok=1; }
  return $ok
}

for phase in $PHASE; do
  say "$phase: kill -9 of the node running the job"
  node_start a --workers 1 --lease $LEASE
  node_start b --workers 1 --lease $LEASE
  job_running "$(node_url a)" "$BODY" || break
  victim=$r
  node_kill9 "$victim"
  tk=$(now)
  echo "   job $id was running on node $victim: killed"
  if [ "$phase" = same-id ]; then
    # a supervisor restarting it at once and again: refused (exit 1) while the dead node's
    # heartbeat is within its lease (issue 20: one live node per id), then taken
    tries=0
    until node_try "$victim" --workers 1 --lease $LEASE; do
      rc=$?
      tries=$((tries + 1))
      grep -q "node id '$victim' belongs to a live node" "$work/$victim.log" && [ "$rc" = 1 ] ||
        { fail "restart under id $victim: exit $rc, $(tail -n 3 "$work/$victim.log")"; break; }
      [ $tries -lt 200 ] || { fail "restart under id $victim refused $tries times"; break; }
      sleep 0.25
    done
    echo "   node $victim started again under the same id after $tries refusal(s) in $(since "$tk") s"
  fi
  wait_for $((LEASE + 60)) "job $id succeeded after node $victim's death" state_is "$(node_url "$other")" "$id" succeeded
  dt=$(since "$tk")
  echo "   succeeded $dt s after the kill (lease ${LEASE} s), attempts $(q "SELECT attempts FROM jobs WHERE id = '$id'"), on node $(q "SELECT node FROM jobs WHERE id = '$id'")"
  [ "$(q "SELECT attempts FROM jobs WHERE id = '$id'")" = 2 ] ||
    fail "job $id: attempts $(q "SELECT attempts FROM jobs WHERE id = '$id'"), not 2 (the dead node's claim, then one more)"
  if [ "$phase" = other ]; then
    [ "$(q "SELECT node FROM jobs WHERE id = '$id'")" = "$other" ] || fail "job $id did not finish on node $other"
  fi
  same_results "$(node_url "$other")" "$id" || true
  for n in a b; do node_stop "$n"; done
  q "DELETE FROM jobs" >/dev/null
done
finish
