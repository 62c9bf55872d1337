#!/bin/sh
# One live node per id (issue 20). Two nodes a and b (one worker each, --lease 8) on one
# PostgreSQL:
#  1. a start under the id of the live node running a job exits 1 naming the id, the live
#     node's host and started_at and the seconds until it would count as dead, and changes
#     nothing: the job keeps its claim (node, attempts 1, lease renewed by its owner), the
#     nodes row keeps its host and started_at, and the job succeeds without running again;
#  2. a cancel of a running job asked on the other node cancels it;
#  3. the node running a job killed -9: a start under its id at once is refused the same way
#     (the dead node's heartbeat is still within its lease), the other node rescues the job
#     (attempts 2) and it succeeds within the lease plus a run of the job (printed), and
#     once the lease has lapsed a start under the id works;
#  4. three starts racing for one new id: one serves, the two others exit 1;
#  5. a node stopped (SIGSTOP) past its lease: a start under its id takes it; the old one,
#     woken, renews nothing, leaves the new row alone and exits 1 saying so.
#   node_id.sh DRIVETRAIN_BINARY
. "$(dirname "$0")/lib.sh"
LEASE=8
# each part's job another physics (an identical one would reuse the stored results)
body() { echo '{"scenario":"local","output":{"duration":6,"discard":'"$1"'},"label":"node-id"}'; }
pg_up
node_start a --workers 1 --lease $LEASE
node_start b --workers 1 --lease $LEASE
# serve_again ID LOG: a serve under --node-id ID; its exit status (0 if it started: then killed)
serve_again() {
  : >"$2"
  _rc=0
  SERVE_HEALTHZ=no serve_spawn "$2" "$2.port" timeout 120 "$BIN" serve --listen 127.0.0.1:0 \
    --db "$PGURL" --node-id "$1" --workers 1 --lease $LEASE || _rc=$?
  if [ $_rc = 0 ]; then kill -TERM $serve_pid; wait $serve_pid || true; return 0; fi
  if [ $_rc = 124 ]; then _rc=0; wait $serve_pid || _rc=$?; fi
  return $_rc
}
refused_ok() {   # LOG ID RC: the refusal's status and message
  [ "$3" = 1 ] || fail "a start under live id $2 exited $3, not 1"
  grep -q "node id '$2' belongs to a live node (host $(hostname), started " "$1" ||
    fail "a start under live id $2: no message naming it and the live node: $(cat "$1")"
  grep -Eq "counts as dead only [0-9.]+ s from now" "$1" ||
    fail "a start under live id $2: the message does not say when it would count as dead"
}

say "1. a second start under a live node's id"
job_running "$(node_url a)" "$(body 5.5)" || finish
victim=$r
row_before=$(q "SELECT host, started_at, left_at IS NULL FROM nodes WHERE id = '$victim'")
job_before=$(q "SELECT node, attempts FROM jobs WHERE id = '$id'")
lease_before=$(q "SELECT lease_until FROM jobs WHERE id = '$id'")
rc=0; serve_again "$victim" "$work/dup1.log" || rc=$?
refused_ok "$work/dup1.log" "$victim" "$rc"
echo "   $(cat "$work/dup1.log")"
[ "$(q "SELECT host, started_at, left_at IS NULL FROM nodes WHERE id = '$victim'")" = "$row_before" ] ||
  fail "the live node's row changed: $row_before -> $(q "SELECT host, started_at, left_at IS NULL FROM nodes WHERE id = '$victim'")"
st=$(q "SELECT state FROM jobs WHERE id = '$id'")
if [ "$st" = running ]; then
  [ "$(q "SELECT node, attempts FROM jobs WHERE id = '$id'")" = "$job_before" ] ||
    fail "job $id's claim changed: $job_before -> $(q "SELECT node, attempts FROM jobs WHERE id = '$id'")"
  # the owner's heartbeat renews the lease; a reset (0) would have shown as a smaller value
  lease_now=$(q "SELECT lease_until FROM jobs WHERE id = '$id'")
  [ "$lease_now" -ge "$lease_before" ] || fail "job $id's lease went back: $lease_before -> $lease_now"
fi
wait_for 300 "job $id succeeded" state_is "$(node_url a)" "$id" succeeded
[ "$(q "SELECT attempts, node IS NULL OR node = '$victim' FROM jobs WHERE id = '$id'")" = "1|t" ] ||
  fail "job $id ran again (attempts|on its node: $(q "SELECT attempts, node FROM jobs WHERE id = '$id'"))"

say "2. a cancel asked on the other node"
job_running "$(node_url a)" "$(body 5.4)" || finish
http POST "$(node_url "$other")/v1/jobs/$id/cancel"
[ "$code" = 202 ] || fail "cancel: $code $body"
wait_for 60 "job $id cancelled (asked on node $other, running on $r)" state_is "$(node_url "$other")" "$id" cancelled

say "3. kill -9 of the node running a job, then a start under its id"
job_running "$(node_url a)" "$(body 5.3)" || finish
victim=$r
node_kill9 "$victim"
tk=$(now)
NOW_MS="CAST(extract(epoch FROM clock_timestamp()) * 1000 AS BIGINT)"
left_ms=$(q "SELECT heartbeat_ms + lease_ms - $NOW_MS FROM nodes WHERE id = '$victim'")
rc=0; serve_again "$victim" "$work/dup3.log" || rc=$?
if [ "$rc" != 0 ] || [ "$left_ms" -gt 4000 ]; then
  refused_ok "$work/dup3.log" "$victim" "$rc"
else   # a loaded machine: the dead node's lease lapsed while the new start came up
  echo "   (the dead node's lease lapsed ($left_ms ms left) before the start registered)"
fi
wait_for $((LEASE + 120)) "job $id succeeded after node $victim's death" state_is "$(node_url "$other")" "$id" succeeded
echo "   succeeded $(since "$tk") s after the kill (lease $LEASE s), attempts $(q "SELECT attempts FROM jobs WHERE id = '$id'")"
[ "$(q "SELECT attempts FROM jobs WHERE id = '$id'")" = 2 ] || fail "job $id: attempts not 2"
dead() { [ "$(q "SELECT left_at IS NOT NULL OR heartbeat_ms + lease_ms < $NOW_MS FROM nodes WHERE id = '$victim'")" = t ]; }
wait_for $((LEASE + 60)) "node $victim dead in the store" dead
node_start "$victim" --workers 1 --lease $LEASE
echo "   node $victim started again under its id once its lease had lapsed"
node_stop "$victim"

say "4. three starts racing for one new id"
for k in 1 2 3; do
  : >"$work/race$k.log"
  rm -f "$work/race$k.port"
  DRIVETRAIN_PORT_FILE="$work/race$k.port" "$BIN" serve --listen 127.0.0.1:0 --db "$PGURL" \
    --node-id racer --workers 1 --lease $LEASE >/dev/null 2>"$work/race$k.log" &
  echo $! >"$work/race$k.pid"
  nodes="$nodes race$k"
done
settled() {   # each has exited or is listening
  for k in 1 2 3; do
    [ -s "$work/race$k.port" ] && continue
    kill -0 "$(cat "$work/race$k.pid")" 2>/dev/null && return 1
  done
  return 0
}
wait_for 120 "the racing starts settled" settled
won=0; lost=0
for k in 1 2 3; do
  p=$(cat "$work/race$k.pid")
  if [ -s "$work/race$k.port" ]; then won=$((won + 1)); kill -TERM "$p"; wait "$p" || true
  else
    rc=0; wait "$p" || rc=$?
    if [ "$rc" = 1 ] && grep -q "node id 'racer' belongs to a live node" "$work/race$k.log"; then
      lost=$((lost + 1))
    else fail "racer $k: exit $rc: $(cat "$work/race$k.log")"; fi
  fi
done
echo "   $won start(s) served, $lost refused"
[ "$won" = 1 ] && [ "$lost" = 2 ] || fail "racing starts: $won served, $lost refused (want 1 and 2)"

say "5. a node stopped past its lease loses its id to a new start, and stops when it wakes"
old_b=$(node_pid b)
echo "$old_b" >"$work/b-old.pid"; nodes="$nodes b-old"   # killed at the end whatever happens
kill -STOP "$old_b"
dead_b() { [ "$(q "SELECT heartbeat_ms + lease_ms < $NOW_MS FROM nodes WHERE id = 'b'")" = t ]; }
wait_for $((LEASE + 60)) "node b dead in the store" dead_b
cp "$work/b.log" "$work/b-old.log"
node_start b --workers 1 --lease $LEASE
new_started=$(q "SELECT started_at FROM nodes WHERE id = 'b'")
kill -CONT "$old_b"
rc=0; wait "$old_b" || rc=$?     # (a hang here is the ctest timeout's)
[ "$rc" = 1 ] || fail "the woken node b exited $rc, not 1"
grep -q "node id 'b' was taken over by another start" "$work/b-old.log" ||
  grep -q "node id 'b' was taken over by another start" "$work/b.log" ||
  fail "the woken node b did not say its id was taken over"
[ "$(q "SELECT started_at, left_at IS NULL FROM nodes WHERE id = 'b'")" = "$new_started|t" ] ||
  fail "the woken node b touched the new start's row: $(q "SELECT started_at, left_at FROM nodes WHERE id = 'b'")"
http GET "$(node_url b)/healthz"
[ "$code" = 200 ] || fail "the new node b does not answer: $code"
node_stop a
node_stop b
finish
